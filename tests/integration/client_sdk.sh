#!/usr/bin/env bash
# The client library as a team links it: installs this build's agent component into a fresh
# prefix (what the agent image holds), configures and builds tests/integration/client_sdk (a
# small agent using find_package(onav-client)), then runs it against a real onav-server on a
# generated split (it plays every episode) and where no server runs (the library's clear error).
# Usage: client_sdk.sh SOURCE_DIR BUILD_DIR
set -euo pipefail
src="$(realpath "$1")"
build="$(realpath "$2")"
work="$build/client-sdk-test"
rm -rf "$work"
mkdir -p "$work"
fail() { echo "client_sdk: FAIL: $*" >&2; exit 1; }
cmake --install "$build" --component agent --prefix "$work/prefix" >/dev/null
cmake -S "$src/tests/integration/client_sdk" -B "$work/build" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$work/prefix" >"$work/configure.log" 2>&1 || { cat "$work/configure.log"; fail "configure"; }
cmake --build "$work/build" >"$work/build.log" 2>&1 || { cat "$work/build.log"; fail "build"; }
agent="$work/build/team-agent"
domain=$((150 + $$ % 50))
export CYCLONEDDS_URI="file://$work/prefix/share/onav/cyclonedds.xml"
"$agent" "$domain" --expect-no-server || fail "no clear error without a server"
"$build/bin/onav-dataset" split --out "$work/split" --train-scenes 0 --val-scenes 1 --test-scenes 0 \
  --episodes-per-scene 3 --seed 8 >"$work/split.log" 2>&1 || { cat "$work/split.log"; fail "split"; }
"$build/bin/onav-server" --split "$work/split/objectnav/val/val.json.gz" --scenes "$work/split/scenes" \
  --mode challenge --out "$work/run" --domain "$domain" 2>"$work/server.log" &
server=$!
trap 'kill "$server" 2>/dev/null || true' EXIT
out="$("$agent" "$domain")" || { cat "$work/server.log"; fail "the team's agent failed: $out"; }
wait "$server" || fail "the server exited non-zero"
trap - EXIT
[ "$out" = "team-agent: 3 episodes" ] || fail "the team's agent said: $out"
[ "$(jq -r .complete "$work/run/results.json")" = true ] || fail "the run is not complete"
[ "$(jq -r '.agents["team-agent"]' "$work/run/results.json")" = 3 ] || fail "results.json does not credit team-agent"
echo "client_sdk: a team's agent built on the installed client library played 3 episodes"
