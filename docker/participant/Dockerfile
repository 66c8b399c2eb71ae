# A participant's agent image, worked through (docker/README.md): the onav-agent image plus a
# trained policy checkpoint, here the starter checkpoint trained by onav-train
# (agent/checkpoints/README.md). Build it from the repository root:
#   docker build -f docker/participant/Dockerfile -t my-team/agent:v1 .
# A team's own checkpoint: COPY it instead and keep the CMD's flags. A team's own C++ agent:
# see docker/participant-cpp/ (a build stage linking onav::client, then the same base).
ARG AGENT_IMAGE=onav-agent
FROM ${AGENT_IMAGE}
COPY agent/checkpoints/onav-starter.ckpt /agent/onav-starter.ckpt
# the starter acts on the server's semantics (a gt-mode server); with a segmenter checkpoint
# beside it, --segmenter /agent/segmenter.ckpt plays challenge mode instead
CMD ["--checkpoint", "/agent/onav-starter.ckpt", "--gt-semantics", "--name", "onav-starter", "--threads", "1", "--quiet"]
