#!/usr/bin/env bash
# Fixture: the server, agent and trainer images, built from this build tree (ONAV_BINARIES=prebuilt),
# and the participant image the tests play (docker/participant/: the starter checkpoint's); the
# random baseline's is the agent image as it is. Then checks each:
# every binary's libraries resolve and it runs, no compiler in the final stage, an unprivileged
# user (not in the trainer's image: it is run by hand, with the user's own -u).
source "$(dirname "$0")/lib.sh"
trap - EXIT
"$src/docker/stage" server agent trainer
base=(--build-arg BASE=onav-base:bookworm --build-arg ONAV_BINARIES=prebuilt)
for image in server agent trainer; do
  start=$SECONDS
  docker build -q -f "$src/docker/$image.Dockerfile" "${base[@]}" -t "onav-$image" "$src" >/dev/null
  log "onav-$image built in $((SECONDS - start)) s ($(docker image inspect -f '{{.Size}}' "onav-$image" | awk '{printf "%.0f MB", $1 / 1e6}'))"
done
start=$SECONDS
docker build -q -f "$src/docker/participant/Dockerfile" --build-arg AGENT_IMAGE=onav-agent \
  -t onav-participant-starter "$src" >/dev/null
log "onav-participant-starter built in $((SECONDS - start)) s"

for image in onav-server onav-agent onav-trainer; do
  docker run --rm --entrypoint /bin/sh "$image" -c '
    set -e
    for b in /usr/local/bin/onav-*; do
      case "$b" in *-entrypoint) continue ;; esac
      if ldd "$b" | grep "not found"; then echo "$b: a library is missing"; exit 1; fi
      "$b" --help >/dev/null || { echo "$b --help failed"; exit 1; }
    done
    for c in cc gcc g++ c++ clang cmake; do
      if command -v "$c" >/dev/null; then echo "a compiler in the final stage: $c"; exit 1; fi
    done
    [ "$(id -u)" -ne 0 ] || [ "$0" = trainer ] || { echo "runs as root"; exit 1; }' "${image#onav-}" || fail "$image"
done
docker run --rm --entrypoint /bin/sh onav-trainer -c '[ -f /usr/local/share/onav/configs/tether-6.yaml ]' ||
  fail "the trainer image has no configurations"
# (grep reads a variable: `cmd | grep -q` under pipefail fails when grep exits before cmd ends)
described="$(docker run --rm --entrypoint /bin/sh onav-participant-starter -c 'onav-agent describe --checkpoint /agent/policy.ckpt')"
grep -q "weights_sha256" <<<"$described" || fail "the participant image's checkpoint does not load"
# the slim agent image: onav-agent and only the libraries it loads; a policy loads and describes
start=$SECONDS
docker build -q -f "$src/docker/agent-slim.Dockerfile" --build-arg BASE=onav-base:bookworm -t onav-agent-slim "$src" >/dev/null
described="$(docker run --rm -v "$src/agent/checkpoints:/c:ro" --entrypoint onav-agent onav-agent-slim describe --checkpoint /c/onav-starter.ckpt)"
grep -q "weights_sha256" <<<"$described" || fail "the slim agent image cannot load a checkpoint"
log "onav-agent-slim built in $((SECONDS - start)) s ($(docker image inspect -f '{{.Size}}' onav-agent-slim | awk '{printf "%.0f MB", $1 / 1e6}'), onav-agent $(docker image inspect -f '{{.Size}}' onav-agent | awk '{printf "%.0f MB", $1 / 1e6}'))"
log "images checked"
