#!/usr/bin/env bash
# Fixture cleanup: stops the private engine by its pid (the images stay in its data root).
source "$(dirname "$0")/lib.sh"
trap - EXIT
"$src/docker/engine" stop "$build/docker-engine"
[ ! -f "$build/docker-engine/dockerd.pid" ] || fail "dockerd's pid file is still there"
log "engine stopped"
