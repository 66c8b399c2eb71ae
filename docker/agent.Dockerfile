# onav-agent's image: the base a participant's agent image is built on (docker/README.md).
# It holds onav-agent (the baselines and the paper's policy, libtorch on CPU), and the client
# library with its headers and CMake package (/usr/local/include/onav, /usr/local/lib/onav,
# find_package(onav-client)) so that a team can link its own C++ agent in a build stage of its
# own. The entry point (docker/entrypoint-agent) connects to the server ONAV_SERVER on DDS
# domain ONAV_DOMAIN and plays until the server has no episode left; its arguments pick the
# agent (--baseline random by default). docker/participant/ adds a checkpoint to it.
#
#   docker build -f docker/agent.Dockerfile -t onav-agent .                     # from source
#   docker/stage agent && docker build -f docker/agent.Dockerfile \
#       --build-arg ONAV_BINARIES=prebuilt -t onav-agent .                      # from build/
#
# BASE and ONAV_BINARIES as in server.Dockerfile.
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
    cmake --build /build --target onav-agent onav_client && \
    DESTDIR=/stage cmake --install /build --component agent --prefix /usr/local --strip

FROM scratch AS prebuilt
COPY build/docker-stage/agent/ /stage/

FROM ${ONAV_BINARIES} AS binaries

FROM ${BASE}
ENV DEBIAN_FRONTEND=noninteractive
# the runtime libraries of onav-agent (ldd), by package; OpenBLAS as libtorch's BLAS
RUN apt-get update -qq && apt-get install -y -qq --no-install-recommends \
      libtorch1.13 libopenblas0-openmp libddsc0debian libssl3 zlib1g >/dev/null && \
    rm -rf /var/lib/apt/lists/* /var/cache/apt/archives/*.deb
COPY --from=binaries /stage/usr/local/ /usr/local/
COPY docker/entrypoint-agent /usr/local/bin/onav-agent-entrypoint
ENV CYCLONEDDS_URI=file:///usr/local/share/onav/cyclonedds-container.xml \
    ONAV_SERVER=server ONAV_DOMAIN=0 OMP_WAIT_POLICY=passive
RUN useradd --no-create-home --uid 10002 --home-dir /nonexistent --shell /usr/sbin/nologin agent
USER agent
ENTRYPOINT ["/usr/local/bin/onav-agent-entrypoint"]
CMD ["--baseline", "random"]
