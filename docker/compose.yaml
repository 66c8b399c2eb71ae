# One evaluation: onav-server serves a split, one agent image plays it (docker/README.md).
# docker-compose v1 (1.29, Debian 12's) and `docker compose` v2 both accept this file (format
# 2.4: no v2-only keys). Set, in the environment or an .env file beside it:
#   ONAV_AGENT_IMAGE  the participant's image (built FROM onav-agent)          required
#   ONAV_DATA         the host folder holding the split and its scenes          required
#   ONAV_SPLIT        the episode file, relative to ONAV_DATA                   required
#   ONAV_RUN_DIR      the host folder for the run directory (writable by uid 10001)  required
#   ONAV_SERVER_IMAGE (onav-server)  ONAV_MODE (challenge)  ONAV_DOMAIN (0)
#   ONAV_AGENT_RESTARTS (3): how often a failed agent is started again
# The run is named on the leaderboard by ONAV_AGENT_IMAGE (results.json's identity.entry).
# The agent's container gets no volume (no scenes, no episodes, no run directory), no
# capabilities, a read-only root filesystem, bounded memory, CPU and processes, and one network
# whose only other member is the server; that network is internal (no route out). Cyclone
# discovers by unicast (docker/dds/cyclonedds-container.xml): the agent names the server.
version: "2.4"

services:
  server:
    image: ${ONAV_SERVER_IMAGE:-onav-server}
    hostname: server
    environment:
      ONAV_SPLIT: /data/${ONAV_SPLIT}
      ONAV_SCENES: /data/scenes
      ONAV_MODE: ${ONAV_MODE:-challenge}
      ONAV_DOMAIN: ${ONAV_DOMAIN:-0}
      ONAV_OUT: /run/onav
      ONAV_ENTRY: ${ONAV_AGENT_IMAGE}
    volumes:
      - ${ONAV_DATA}:/data:ro
      - ${ONAV_RUN_DIR}:/run/onav
    networks: [evaluation]

  agent:
    image: ${ONAV_AGENT_IMAGE}
    hostname: agent
    depends_on: [server]
    environment:
      ONAV_SERVER: server
      ONAV_DOMAIN: ${ONAV_DOMAIN:-0}
    # an agent that fails (its link cut for longer than the lease, a crash) comes back and plays
    # on: the server recorded the episode it was in as failed, once. Bounded: an agent that
    # cannot play the server's mode says so once (onav-agent exits 3) and the server ends the
    # run with the reason (exit 4); the few restarts after it find no server and stop.
    restart: on-failure:${ONAV_AGENT_RESTARTS:-3}
    read_only: true
    tmpfs: [/tmp]
    cap_drop: [ALL]
    security_opt: [no-new-privileges:true]
    mem_limit: ${ONAV_AGENT_MEMORY:-4g}
    cpus: ${ONAV_AGENT_CPUS:-1.0}
    pids_limit: 256
    networks: [evaluation]

networks:
  evaluation:
    internal: true
