#!/usr/bin/env bash
# compose.yaml end to end: the server image serves a small split to the random baseline's
# image; the run finishes, results.json is complete and the journal holds each episode once;
# both containers exit 0.
source "$(dirname "$0")/lib.sh"
make_split "$work/data" 6 3
new_run_dir "$work/run"
export ONAV_AGENT_IMAGE=onav-agent ONAV_DATA="$work/data" ONAV_SPLIT=objectnav/val/val.json.gz \
  ONAV_RUN_DIR="$work/run" ONAV_DOMAIN=3
start=$SECONDS
compose up -d >/dev/null 2>&1 || { compose up -d; fail "compose up"; }
expect_exit_zero server 300
expect_exit_zero agent 60
each_episode_once "$work/run" 6
[ "$(jq -r '.agents | keys | join(",")' "$work/run/results.json")" = random ] || fail "results.json's agent is not random"
log "6 episodes through compose in $((SECONDS - start)) s"
