#!/usr/bin/env bash
# compose.yaml with compose.secure.yaml: identities minted by this build's onav-security on the
# host, mounted read-only into the server and agent images; the agent plays every episode over
# DDS Security and the results credit its authenticated name, not the one it claims.
source "$(dirname "$0")/lib.sh"
make_split "$work/data" 4 3
new_run_dir "$work/run"
sec="$work/sec"
"$build/bin/onav-security" init "$sec" >/dev/null
"$build/bin/onav-security" add-agent "$sec" team-a >/dev/null
# the images' users read their own identity only (its key is 0600)
chown -R 10001 "$sec/server"
chown -R 10002 "$sec/agents/team-a"
cp "$src/docker/compose.secure.yaml" "$work/override.yaml"
export ONAV_AGENT_IMAGE=onav-agent ONAV_DATA="$work/data" ONAV_SPLIT=objectnav/val/val.json.gz \
  ONAV_RUN_DIR="$work/run" ONAV_DOMAIN=7 ONAV_SECURITY_SERVER="$sec/server" \
  ONAV_SECURITY_AGENT="$sec/agents/team-a"
start=$SECONDS
compose up -d >/dev/null 2>&1 || { compose up -d; fail "compose up"; }
expect_exit_zero server 300
expect_exit_zero agent 60
each_episode_once "$work/run" 4
# (a here-string: `cmd | grep -q` fails under pipefail when grep exits before cmd is done)
server_log="$(compose logs server 2>&1)"
grep -q "DDS Security as 'server'" <<<"$server_log" || fail "the server did not run secure: $(tail -5 <<<"$server_log")"
[ "$(jq -r '.agents | keys | join(",")' "$work/run/results.json")" = team-a ] ||
  fail "results.json credits $(jq -c .agents "$work/run/results.json"), not team-a"
log "4 episodes over DDS Security through compose in $((SECONDS - start)) s"
