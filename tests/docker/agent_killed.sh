#!/usr/bin/env bash
# The agent's container is killed mid-episode (SIGKILL) and a new one started in its place:
# the server records the killed agent's episode as failed once, the new agent plays the rest,
# and the run finishes with each episode recorded once.
source "$(dirname "$0")/lib.sh"
make_split "$work/data" 10 6
new_run_dir "$work/run"
cat >"$work/override.yaml" <<'YAML'
version: "2.4"
services:
  agent:
    command: ["--baseline", "random", "--stop-probability", "0.002"]
YAML
export ONAV_AGENT_IMAGE=onav-agent ONAV_DATA="$work/data" ONAV_SPLIT=objectnav/val/val.json.gz \
  ONAV_RUN_DIR="$work/run" ONAV_DOMAIN=5
compose up -d >/dev/null 2>&1 || { compose up -d; fail "compose up"; }
wait_journal "$work/run" 2 240
sleep 0.5  # into the next episode
old="$(container_of agent)"
docker kill "$old" >/dev/null
log "killed the agent after $(journal_lines "$work/run") episodes"
compose up -d --no-deps --force-recreate agent >/dev/null 2>&1 || fail "starting a new agent"
[ "$(container_of agent)" != "$old" ] || fail "no new agent container"
expect_exit_zero server 400
each_episode_once "$work/run" 10
lost="$(jq -r 'select(.failed) | .reason' "$work/run/episodes.jsonl" | grep -c "lost" || true)"
[ "$lost" = 1 ] || { jq -c 'select(.failed) | {episode_id, reason}' "$work/run/episodes.jsonl" >&2; fail "$lost episodes recorded as lost, not 1"; }
log "run complete: 10 episodes once each, the killed agent's episode recorded failed once"
