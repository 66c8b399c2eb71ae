#!/usr/bin/env bash
# The agent's link is cut mid-run (docker network disconnect) for longer than the liveliness
# lease, then restored. The server loses the agent and records the episode it was in as failed
# (the challenge's rule for an agent that goes away); the agent's next call fails, it exits
# non-zero, compose's restart policy brings it back and it plays on. The run finishes with each
# episode recorded once: nothing lost, nothing doubled.
source "$(dirname "$0")/lib.sh"
make_split "$work/data" 10 4
new_run_dir "$work/run"
# short call timeouts so that the cut agent notices within seconds, not the default minute
cat >"$work/override.yaml" <<'YAML'
version: "2.4"
services:
  agent:
    command: ["--baseline", "random", "--stop-probability", "0.002", "--timeout", "8"]
YAML
export ONAV_AGENT_IMAGE=onav-agent ONAV_DATA="$work/data" ONAV_SPLIT=objectnav/val/val.json.gz \
  ONAV_RUN_DIR="$work/run" ONAV_DOMAIN=4
compose up -d >/dev/null 2>&1 || { compose up -d; fail "compose up"; }
wait_journal "$work/run" 2 240
network="${project}_evaluation"
agent="$(container_of agent)"
before="$(journal_lines "$work/run")"
docker network disconnect "$network" "$agent"
log "cut the agent's link after $before episodes"
sleep 6
docker network connect "$network" "$agent" 2>/dev/null || true  # a restarted container may be back already
log "restored it"
expect_exit_zero server 400
each_episode_once "$work/run" 10
restarts="$(docker inspect -f '{{.RestartCount}}' "$agent")"
lost="$(jq -r 'select(.failed) | .reason' "$work/run/episodes.jsonl" | grep -c "lost" || true)"
log "run complete: 10 episodes once each, $lost recorded failed as lost, agent restarted $restarts times"
(( lost <= 1 )) || fail "$lost episodes lost to one cut"
