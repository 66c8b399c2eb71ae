# A participant's agent image, worked through (docker/README.md): the onav-agent image plus a
# trained policy checkpoint, by default the starter checkpoint trained by onav-train
# (agent/checkpoints/README.md). Build it from the repository root:
#   docker build -f docker/participant/Dockerfile -t my-team/agent:v1 .
#   docker build -f docker/participant/Dockerfile --build-arg CHECKPOINT=path/in/repo.ckpt \
#     --build-arg NAME=my-team --build-arg PLAY_ARGS="--gt-semantics --stop-threshold 0.9" -t my-team/agent:v2 .
# A team's own C++ agent instead: a build stage FROM onav-agent with a compiler, linking
# find_package(onav-client) (docker/README.md), then this image's base with its binary as the
# entry point.
ARG AGENT_IMAGE=onav-agent
FROM ${AGENT_IMAGE}
ARG CHECKPOINT=agent/checkpoints/onav-starter.ckpt
ARG NAME=onav-starter
# onav-agent play's options for this checkpoint (agent/checkpoints/README.md says which each
# needs): --gt-semantics plays a gt-mode server on its semantics; --segmenter
# /agent/segmenter.ckpt (with SEGMENTER) plays challenge mode; --stop-threshold P, --head ...
ARG PLAY_ARGS=--gt-semantics
# the segmenter beside the policy, for challenge mode (PLAY_ARGS="--segmenter /agent/segmenter.ckpt")
ARG SEGMENTER=agent/checkpoints/onav-segmenter.ckpt
COPY ${CHECKPOINT} /agent/policy.ckpt
COPY ${SEGMENTER} /agent/segmenter.ckpt
ENV ONAV_AGENT_NAME=${NAME} ONAV_PLAY_ARGS=${PLAY_ARGS}
CMD ["--checkpoint", "/agent/policy.ckpt", "--threads", "1", "--quiet"]
