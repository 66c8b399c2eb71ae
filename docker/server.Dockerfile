# onav-server's image: onav-server, onav-dataset, onav-eval, onav-replay and onav-leaderboard,
# Mesa's llvmpipe for headless EGL, no compiler. Its entry point (docker/entrypoint-server)
# serves the split ONAV_SPLIT of scenes ONAV_SCENES in mode ONAV_MODE on DDS domain
# ONAV_DOMAIN into the run directory ONAV_OUT; arguments after the image name go to onav-server.
#
#   docker build -f docker/server.Dockerfile -t onav-server .                  # from source
#   docker/stage server && docker build -f docker/server.Dockerfile \
#       --build-arg ONAV_BINARIES=prebuilt -t onav-server .                    # from build/
#
# BASE: the Debian 12 image everything starts from (a local debootstrap image where no registry
# is reachable: docker/engine makes onav-base:bookworm). ONAV_BINARIES: "source" compiles onav
# in the image (ccache in a cache mount: needs BuildKit, DOCKER_BUILDKIT=1), "prebuilt" copies
# what docker/stage installed from this checkout's build tree into build/docker-stage/server.
ARG BASE=debian:bookworm-slim
ARG ONAV_BINARIES=source

FROM ${BASE} AS source
ENV DEBIAN_FRONTEND=noninteractive CCACHE_DIR=/ccache
COPY scripts/setup /src/scripts/setup
RUN /src/scripts/setup --no-build --no-test-tools && rm -rf /var/lib/apt/lists/*
COPY . /src
RUN --mount=type=cache,target=/ccache \
    cmake -S /src -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER_LAUNCHER=ccache \
      -DCMAKE_C_COMPILER_LAUNCHER=ccache >/dev/null && \
    cmake --build /build --target onav-server onav-dataset onav-eval onav-replay onav-leaderboard && \
    DESTDIR=/stage cmake --install /build --component server --prefix /usr/local --strip

FROM scratch AS prebuilt
COPY build/docker-stage/server/ /stage/

FROM ${ONAV_BINARIES} AS binaries

FROM ${BASE}
ENV DEBIAN_FRONTEND=noninteractive
# the runtime libraries of the binaries (ldd), by package; Mesa's EGL and llvmpipe render
RUN apt-get update -qq && apt-get install -y -qq --no-install-recommends \
      libddsc0debian libode8 librecast1 libassimp5 libssl3 openssl zlib1g \
      libegl1 libgles2 libegl-mesa0 libgl1-mesa-dri \
      libopencv-core406 libopencv-imgproc406 libopencv-imgcodecs406 libopencv-videoio406 >/dev/null && \
    rm -rf /var/lib/apt/lists/* /var/cache/apt/archives/*.deb
COPY --from=binaries /stage/usr/local/ /usr/local/
COPY docker/entrypoint-server /usr/local/bin/onav-server-entrypoint
ENV CYCLONEDDS_URI=file:///usr/local/share/onav/cyclonedds-container.xml \
    ONAV_MODE=challenge ONAV_DOMAIN=0 ONAV_OUT=/run/onav
# the server renders and writes its run directory as an unprivileged user
RUN useradd --no-create-home --uid 10001 --home-dir /nonexistent --shell /usr/sbin/nologin onav && \
    mkdir -p /run/onav && chown onav /run/onav
USER onav
ENTRYPOINT ["/usr/local/bin/onav-server-entrypoint"]
