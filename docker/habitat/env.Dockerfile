# onav-habitat-env: the evaluation environment a challenge participant talks to, as EvalAI's
# was: onav-server and onav-habitat-bridge in one container, DDS between them on loopback only,
# so the participant's network reaches nothing but the bridge's gRPC port (8085). Its entry
# point (docker/habitat/entrypoint-env) serves ONAV_SPLIT of ONAV_SCENES in ONAV_MODE into
# ONAV_OUT and exits with the server's code. Build from the repository root, on the server
# image, after `docker/stage python`:
#   docker build -f docker/habitat/env.Dockerfile --build-arg BASE=onav-server -t onav-habitat-env .
ARG BASE=onav-server
FROM ${BASE}
USER root
ENV DEBIAN_FRONTEND=noninteractive
RUN apt-get update -qq && apt-get install -y -qq --no-install-recommends \
      python3 python3-numpy python3-yaml python3-grpcio python3-protobuf >/dev/null && \
    rm -rf /var/lib/apt/lists/* /var/cache/apt/archives/*.deb
COPY build/docker-stage/python/usr/local/ /usr/local/
COPY docker/habitat/entrypoint-env /usr/local/bin/onav-habitat-env-entrypoint
RUN python3 -c "import habitat, onav, evaluation_pb2_grpc"
# DDS on loopback (server and bridge share the container), not the server image's eth0 setup
ENV CYCLONEDDS_URI=file:///usr/local/share/onav/cyclonedds.xml
USER onav
EXPOSE 8085
ENTRYPOINT ["/usr/local/bin/onav-habitat-env-entrypoint"]
