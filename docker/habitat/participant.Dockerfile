# onav-habitat: what a Habitat Challenge submission's Dockerfile builds FROM instead of the
# challenge's image (docs/HABITAT.md). A team's Dockerfile stays as it was but for its FROM line:
#   FROM onav-habitat
#   ADD agent.py agent.py
#   ADD submission.sh submission.sh
#   ADD configs/challenge_objectnav2021.local.rgbd.yaml /challenge_objectnav2021.local.rgbd.yaml
#   ENV AGENT_EVALUATION_TYPE remote
#   ENV TRACK_CONFIG_FILE "/challenge_objectnav2021.local.rgbd.yaml"
#   CMD ["/bin/bash", "-c", "source activate habitat && export PYTHONPATH=/evalai-remote-evaluation:$PYTHONPATH && export CHALLENGE_CONFIG_FILE=$TRACK_CONFIG_FILE && bash submission.sh"]
# It holds Debian's python3 as `python`, numpy, torch (python3-torch, CPU), gRPC and onav's
# Python packages (the `habitat` compatibility package, `onav`, evaluation_pb2*); `source
# activate habitat` is a no-op here (there is no conda). Build from the repository root after
# `docker/stage python`:
#   docker build -f docker/habitat/participant.Dockerfile --build-arg BASE=onav-base:bookworm -t onav-habitat .
ARG BASE=debian:bookworm-slim
FROM ${BASE}
ENV DEBIAN_FRONTEND=noninteractive
RUN apt-get update -qq && apt-get install -y -qq --no-install-recommends \
      python3 python-is-python3 python3-numpy python3-yaml python3-grpcio python3-protobuf python3-torch \
      libddsc0debian libssl3 >/dev/null && \
    rm -rf /var/lib/apt/lists/* /var/cache/apt/archives/*.deb
COPY build/docker-stage/python/usr/local/ /usr/local/
COPY docker/habitat/activate /usr/local/bin/activate
COPY tests/python/submission/challenge_objectnav.local.rgbd.yaml /challenge_objectnav.local.rgbd.yaml
RUN mkdir -p /evalai-remote-evaluation && python -c "import habitat, onav, evaluation_pb2_grpc, torch, numpy"
# as the challenge's image set them; EVALENV_ADDPORT is the evaluation environment's address
# (docker/habitat/compose.yaml: env:8085); habitat's client sleeps ONAV_HABITAT_REMOTE_SLEEP s
# before its first call, 60 as habitat-lab's did
ENV AGENT_EVALUATION_TYPE=remote EVALENV_ADDPORT=env:8085 ONAV_HABITAT_REMOTE_SLEEP=60 \
    TRACK_CONFIG_FILE=/challenge_objectnav.local.rgbd.yaml CHALLENGE_CONFIG_FILE=/challenge_objectnav.local.rgbd.yaml \
    CYCLONEDDS_URI=file:///usr/local/share/onav/cyclonedds.xml
WORKDIR /
CMD ["/bin/bash", "-c", "export CHALLENGE_CONFIG_FILE=$TRACK_CONFIG_FILE && bash submission.sh"]
