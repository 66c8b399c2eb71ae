#!/usr/bin/env bash
# Fixture: the private engine (docker/engine) and the base image, made when missing.
source "$(dirname "$0")/lib.sh"
trap - EXIT
start=$SECONDS
"$src/docker/engine" start "$build/docker-engine"
docker image inspect onav-base:bookworm >/dev/null || fail "no base image"
log "engine and base image ready in $((SECONDS - start)) s"
