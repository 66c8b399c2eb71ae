# A Habitat Challenge submission's evaluation (docs/HABITAT.md): the participant's image (built
# FROM onav-habitat) plays over habitat's remote protocol against onav-habitat-env (onav-server
# + onav-habitat-bridge). docker-compose v1 and `docker compose` v2 both read it. Set:
#   ONAV_PARTICIPANT_IMAGE  the submission's image                          required
#   ONAV_DATA, ONAV_SPLIT, ONAV_RUN_DIR   as in docker/compose.yaml         required
#   ONAV_ENV_IMAGE (onav-habitat-env)  ONAV_MODE (challenge)  ONAV_AGENT_RESTARTS (3)
#   ONAV_HABITAT_REMOTE_SLEEP (60: the seconds habitat's client waits before its first call)
# The participant gets no volume, no capabilities, a read-only root file system, bounded memory,
# CPU and processes, and one internal network whose only other member is the environment, where
# nothing but the bridge's port 8085 listens (DDS stays on the environment's loopback).
version: "2.4"

services:
  env:
    image: ${ONAV_ENV_IMAGE:-onav-habitat-env}
    hostname: env
    environment:
      ONAV_SPLIT: /data/${ONAV_SPLIT}
      ONAV_SCENES: /data/scenes
      ONAV_MODE: ${ONAV_MODE:-challenge}
      ONAV_OUT: /run/onav
      ONAV_ENTRY: ${ONAV_PARTICIPANT_IMAGE}
    volumes:
      - ${ONAV_DATA}:/data:ro
      - ${ONAV_RUN_DIR}:/run/onav
    networks: [submission]

  participant:
    image: ${ONAV_PARTICIPANT_IMAGE}
    hostname: participant
    depends_on: [env]
    environment:
      EVALENV_ADDPORT: env:8085
      ONAV_HABITAT_REMOTE_SLEEP: ${ONAV_HABITAT_REMOTE_SLEEP:-60}
    restart: on-failure:${ONAV_AGENT_RESTARTS:-3}
    read_only: true
    tmpfs: [/tmp]
    cap_drop: [ALL]
    security_opt: [no-new-privileges:true]
    mem_limit: ${ONAV_AGENT_MEMORY:-4g}
    cpus: ${ONAV_AGENT_CPUS:-1.0}
    pids_limit: 256
    networks: [submission]

networks:
  submission:
    internal: true
