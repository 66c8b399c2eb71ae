# A participant's agent image, worked through (docker/README.md): the onav-agent image plus a
# trained policy checkpoint, by default the starter checkpoint trained by onav-train
# (agent/checkpoints/README.md). Build it from the repository root:
#   docker build -f docker/participant/Dockerfile -t my-team/agent:v1 .
#   docker build -f docker/participant/Dockerfile --build-arg CHECKPOINT=path/in/repo.ckpt \
#     --build-arg NAME=my-team -t my-team/agent:v2 .
# A team's own C++ agent instead: a build stage FROM onav-agent with a compiler, linking
# find_package(onav-client) (docker/README.md), then this image's base with its binary as the
# entry point.
ARG AGENT_IMAGE=onav-agent
FROM ${AGENT_IMAGE}
ARG CHECKPOINT=agent/checkpoints/onav-starter.ckpt
ARG NAME=onav-starter
COPY ${CHECKPOINT} /agent/policy.ckpt
ENV ONAV_AGENT_NAME=${NAME}
# the policy acts on the server's semantics (a gt-mode server); with a segmenter checkpoint
# beside it, --segmenter /agent/segmenter.ckpt plays challenge mode instead
CMD ["--checkpoint", "/agent/policy.ckpt", "--gt-semantics", "--threads", "1", "--quiet"]
