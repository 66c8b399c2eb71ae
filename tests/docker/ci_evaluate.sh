#!/usr/bin/env bash
# docker/ci/evaluate, leaderboard-style CI: the starter checkpoint's participant image against
# its own stored result (docker/ci/baseline: passes, exit 0), and the random baseline's image
# against the same (significantly worse: exit 3), on the minival split (the starter's 200 val
# episodes: fewer would not tell the two apart, agent/checkpoints/README.md).
source "$(dirname "$0")/lib.sh"
trap - EXIT
baseline="$src/docker/ci/baseline"
start=$SECONDS
set +e
DOCKER=/usr/bin/docker "$src/docker/ci/evaluate" onav-participant-starter --baseline "$baseline" --out "$work/pass" \
  >"$work/pass.log" 2>&1
pass=$?
DOCKER=/usr/bin/docker "$src/docker/ci/evaluate" onav-agent --baseline "$baseline" --out "$work/fail" --minival "$work/pass/minival" \
  >"$work/fail.log" 2>&1
fail_code=$?
set -e
cat "$work/pass.log"
cat "$work/fail.log"
[ "$pass" = 0 ] || fail "the starter image against its own baseline exited $pass, not 0"
[ "$fail_code" = 3 ] || fail "the random image against the starter's baseline exited $fail_code, not 3"
grep -q "PASS: not significantly worse" "$work/pass.log" || fail "no PASS verdict"
grep -q "FAIL: significantly worse" "$work/fail.log" || fail "no FAIL verdict"
log "evaluate: the checkpoint passes, the random baseline fails, in $((SECONDS - start)) s"
