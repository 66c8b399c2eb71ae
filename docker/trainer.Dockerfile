# onav-train's image: the trainer (spec/METHOD.md) with Debian's libtorch on CPU, Mesa's
# llvmpipe for its environments' rendering, and onav-dataset to make a split.
#
#   docker build -f docker/trainer.Dockerfile -t onav-trainer .                 # from source
#   docker/stage trainer && docker build -f docker/trainer.Dockerfile \
#       --build-arg ONAV_BINARIES=prebuilt -t onav-trainer .                    # from build/
#   docker run --rm -v $PWD/data:/data -v $PWD/runs:/runs onav-trainer \
#       run --config /usr/local/share/onav/configs/tether-6.yaml --split /data/split --out /runs/r1
#
# A CUDA build of libtorch: Debian 12 packages libtorch for CPU only. Build this image FROM an
# NVIDIA CUDA base (BASE=nvidia/cuda:12.1.1-cudnn8-devel-ubuntu22.04 or a Debian one), unpack
# PyTorch's C++ distribution (libtorch-cxx11-abi-shared-with-deps-<version>+cu121.zip) into
# /opt/libtorch in the source stage, configure with -DCMAKE_PREFIX_PATH=/opt/libtorch (CMake's
# find_package(Torch) then takes it over Debian's), copy /opt/libtorch/lib into the final stage
# instead of the libtorch1.13 package, and run with `docker run --gpus all` (the NVIDIA
# container toolkit). The renderer uses the NVIDIA EGL device with --cuda-device. Not built or
# tested here (no GPU, no registry).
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
    cmake --build /build --target onav-train onav-dataset && \
    DESTDIR=/stage cmake --install /build --component trainer --prefix /usr/local --strip

FROM scratch AS prebuilt
COPY build/docker-stage/trainer/ /stage/

FROM ${ONAV_BINARIES} AS binaries

FROM ${BASE}
ENV DEBIAN_FRONTEND=noninteractive
RUN apt-get update -qq && apt-get install -y -qq --no-install-recommends \
      libtorch1.13 libopenblas0-openmp libddsc0debian libssl3 zlib1g \
      libode8 librecast1 libassimp5 libyaml-cpp0.7 libprotobuf32 libisal2 \
      libegl1 libgles2 libegl-mesa0 libgl1-mesa-dri \
      libopencv-core406 libopencv-imgproc406 libopencv-imgcodecs406 gnuplot-nox >/dev/null && \
    rm -rf /var/lib/apt/lists/* /var/cache/apt/archives/*.deb
COPY --from=binaries /stage/usr/local/ /usr/local/
ENV OMP_WAIT_POLICY=passive
ENTRYPOINT ["/usr/local/bin/onav-train"]
