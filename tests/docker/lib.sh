# Shared by tests/docker/*.sh (sourced): the private engine's client, compose on a project of
# the test's own, a small split made with this build's onav-dataset, and checks of a run
# directory. Each test script takes SOURCE_DIR BUILD_DIR (tests/docker/CMakeLists.txt).
set -euo pipefail
src="$(realpath "$1")"
build="$(realpath "$2")"
name="$(basename "$0" .sh)"
work="$build/docker-test/$name"
export DOCKER_HOST="unix://$build/docker-engine/docker.sock"
# Debian's client (it does BuildKit); /usr/local/bin/docker may lack buildx
docker() { /usr/bin/docker "$@"; }
export DOCKER_BUILDKIT=1
project="onav${name//[^a-z0-9]/}"

log() { echo "[$name $(date +%T)] $*"; }
fail() { echo "[$name] FAIL: $*" >&2; exit 1; }

rm -rf "$work"
mkdir -p "$work"

# make_split DIR EPISODES SEED [onav-dataset split options...]: one generated val house
make_split() {
  local dir="$1" episodes="$2" seed="$3"
  shift 3
  "$build/bin/onav-dataset" split --out "$dir" --train-scenes 0 --val-scenes 1 --test-scenes 0 \
    --episodes-per-scene "$episodes" --seed "$seed" "$@" >"$dir.log" 2>&1 || { cat "$dir.log"; fail "onav-dataset split"; }
}

# new_run_dir DIR: empty, writable by the server image's user (uid 10001)
new_run_dir() { rm -rf "$1"; mkdir -p "$1"; chown 10001 "$1"; }

# compose ARGS...: docker/compose.yaml (+ $work/override.yaml when there), this test's project
compose() {
  local files=(-f "$src/docker/compose.yaml")
  [ -f "$work/override.yaml" ] && files+=(-f "$work/override.yaml")
  docker-compose "${files[@]}" -p "$project" "$@"
}

container_of() { compose ps -q "$1"; }

# wait_exit SERVICE SECONDS: waits for the service's container to exit; prints its exit code
wait_exit() {
  local id
  id="$(container_of "$1")"
  [ -n "$id" ] || fail "no container for $1"
  timeout "$2" /usr/bin/docker wait "$id" || { compose logs --tail 40 >&2; fail "$1 did not exit within $2 s"; }
}

# expect_exit_zero SERVICE SECONDS: waits for the service's container to exit and fails, with
# the logs, unless it exited 0
expect_exit_zero() {
  local code
  code="$(wait_exit "$1" "$2")"
  [ "$code" = 0 ] || { compose logs --tail 40 >&2; fail "the $1 exited $code"; }
}

# journal_lines RUN_DIR: the journal's number of lines
journal_lines() { [ -f "$1/episodes.jsonl" ] && wc -l <"$1/episodes.jsonl" || echo 0; }

# wait_journal RUN_DIR N SECONDS: until the journal holds at least N episodes
wait_journal() {
  local deadline=$((SECONDS + $3))
  while (($(journal_lines "$1") < $2)); do
    ((SECONDS < deadline)) || { compose logs --tail 40 >&2; fail "fewer than $2 episodes in $1 after $3 s"; }
    sleep 0.2
  done
}

# each_episode_once RUN_DIR N: results.json complete with N episodes, the journal holds N lines,
# each episode id once
each_episode_once() {
  local dir="$1" n="$2"
  [ -f "$dir/results.json" ] || fail "no results.json in $dir"
  [ "$(jq -r .complete "$dir/results.json")" = true ] || fail "results.json is not complete"
  [ "$(jq -r .episodes "$dir/results.json")" = "$n" ] || fail "results.json has $(jq -r .episodes "$dir/results.json") episodes, not $n"
  local lines unique
  lines="$(journal_lines "$dir")"
  unique="$(jq -r .episode_id "$dir/episodes.jsonl" | sort -u | wc -l)"
  [ "$lines" = "$n" ] || fail "the journal has $lines lines for $n episodes"
  [ "$unique" = "$n" ] || fail "the journal has $unique distinct episodes of $n"
}

cleanup() { compose down -v --remove-orphans >/dev/null 2>&1 || true; }
trap cleanup EXIT
