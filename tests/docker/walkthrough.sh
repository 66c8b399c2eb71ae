#!/usr/bin/env bash
# docker/README.md as a reader meets it: every ```sh block of the page, in order and as written,
# in a copy of this checkout (its build/ this build tree, bind-mounted in a private mount
# namespace), with none of the variables the page does not set (no DOCKER, no DOCKER_HOST): the
# engine, the images, a participant's image, a split made in the server image, two evaluations
# through compose, the leaderboard and docker/ci/evaluate. Then what the page promises is
# checked, and the two things it says but does not run: the random image fails the CI against
# the starter's baseline (exit 3), and an image that cannot play the server's mode ends the run
# once with the reason (the server exits 4).
source "$(dirname "$0")/lib.sh"
trap - EXIT
start=$SECONDS
clone="$work/clone"
mkdir -p "$clone/build" "$work/tmp"
# the checkout as it is (tracked and new files, not what git ignores), without its build
(cd "$src" && git ls-files -co --exclude-standard -z | grep -zv '^build/' | xargs -0 cp --parents -a -t "$clone")
awk '/^```sh$/ {on = 1; next} /^```/ {on = 0} on' "$src/docker/README.md" >"$work/readme.sh"
[ -s "$work/readme.sh" ] || fail "docker/README.md has no sh block"
log "docker/README.md: $(grep -c . "$work/readme.sh") lines of commands"

set +e
env -u DOCKER -u DOCKER_HOST -u DOCKER_BUILDKIT TMPDIR="$work/tmp" \
  unshare --mount --propagation private -- bash -c '
    set -euo pipefail
    mount --bind "$1" "$2/build"
    cd "$2"
    bash -euxo pipefail "$3"' walkthrough "$build" "$clone" "$work/readme.sh" >"$work/readme.log" 2>&1
code=$?
set -e
cat "$work/readme.log"
[ "$code" = 0 ] || fail "docker/README.md's commands exited $code"
log "docker/README.md's commands ran in $((SECONDS - start)) s"

# what the page says they make
for team in team-a team-b; do each_episode_once "$clone/runs/$team" 6; done
[ "$(jq -r .identity.entry "$clone/runs/team-a/results.json")" = team-a/agent:v1 ] || fail "team-a's run is not named by its image"
jq -e '.finished_at | test("^[0-9]{4}-[0-9]{2}-[0-9]{2}T")' "$clone/runs/team-a/results.json" >/dev/null ||
  fail "results.json has no finished_at"
grep -q "^wrote /out/objectnav/ test$" "$work/readme.log" || fail "onav-dataset split did not say it wrote only test"
for f in leaderboard.md index.html leaderboard.json; do [ -s "$clone/site/$f" ] || fail "no site/$f"; done
grep -q "team-a/agent:v1" "$clone/site/leaderboard.md" || fail "the leaderboard does not name team-a's image"
grep -q "Success per goal category" "$clone/site/leaderboard.md" || fail "no per-category table"
grep -q "<svg" "$clone/site/index.html" || fail "no per-category chart"
grep -q "PASS: not significantly worse" "$work/readme.log" || fail "docker/ci/evaluate gave no PASS verdict"
grep -q "docker/ci/evaluate: server: .*/200 episodes" "$work/readme.log" || fail "docker/ci/evaluate showed no progress"
# the CI's table and verdict (the log's last leaderboard) name no path of this machine
ci_table="$(tac "$work/readme.log" | sed -n '1,/^# Leaderboard/p')"
if grep -q "$src\|$build" <<<"$ci_table"; then
  fail "the CI table names this machine's paths"
fi

# the random baseline against the starter's stored run: significantly worse (exit 3)
minival="$(ls -d "$work"/tmp/onav-evaluate.*/minival | head -1)"
set +e
(cd "$clone" && env -u DOCKER PATH="/usr/bin:$PATH" docker/ci/evaluate onav-agent --baseline docker/ci/baseline \
  --minival "$minival" --out "$work/random") >"$work/random.log" 2>&1
code=$?
set -e
cat "$work/random.log"
[ "$code" = 3 ] || fail "the random image against the starter's baseline exited $code, not 3"
grep -q "FAIL: significantly worse" "$work/random.log" || fail "no FAIL verdict"

# an image that cannot play the server's mode: the gt-semantics participant on a challenge server
make_split "$work/data" 2 11
new_run_dir "$work/refused"
export ONAV_AGENT_IMAGE=team-a/agent:v1 ONAV_DATA="$work/data" ONAV_SPLIT=objectnav/val/val.json.gz \
  ONAV_RUN_DIR="$work/refused" ONAV_MODE=challenge ONAV_DOMAIN=5
trap cleanup EXIT
compose up -d >/dev/null 2>&1 || { compose up -d; fail "compose up"; }
code="$(wait_exit server 180)"
[ "$code" = 4 ] || { compose logs --tail 40 >&2; fail "the server exited $code, not 4, for an agent that cannot play its mode"; }
# (grep reads a variable: `cmd | grep -q` under pipefail fails when grep exits before cmd ends)
server_log="$(compose logs --no-color server 2>&1)"
grep -q "cannot play this run: .*sends no semantics" <<<"$server_log" ||
  { compose logs --tail 40 >&2; fail "the server's log does not say why"; }
agent_log="$(compose logs --no-color agent 2>&1)"
grep -q "cannot play this server" <<<"$agent_log" || { echo "$agent_log" | tail -20 >&2; fail "the agent's log does not say why"; }
log "the walkthrough, the CI's failing case and the refused mode in $((SECONDS - start)) s"
