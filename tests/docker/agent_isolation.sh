#!/usr/bin/env bash
# What an agent container can reach, under compose.yaml's settings: from inside it the scenes,
# the episodes and the run directory cannot be read (they are in no volume of its own and the
# server's container shares no file system with it), its root file system is read-only, it has
# no capabilities and no way to gain any, its memory and processes are bounded, it has no route
# off the evaluation network and no TCP service on the server to talk to, and over DDS the
# challenge-mode server gives it a session without semantics.
source "$(dirname "$0")/lib.sh"
make_split "$work/data" 4 7
new_run_dir "$work/run"
cat >"$work/override.yaml" <<'YAML'
version: "2.4"
services:
  agent:
    image: onav-participant-starter
    entrypoint: ["/bin/sleep", "600"]
    command: []
YAML
export ONAV_AGENT_IMAGE=onav-participant-starter ONAV_DATA="$work/data" ONAV_SPLIT=objectnav/val/val.json.gz \
  ONAV_RUN_DIR="$work/run" ONAV_DOMAIN=6
compose up -d >/dev/null 2>&1 || { compose up -d; fail "compose up"; }
agent="$(container_of agent)"
inside() { docker exec "$agent" /bin/bash -c "$1"; }

# files: nothing of the split or the run anywhere in the container
[ -z "$(inside 'find / -xdev \( -name "*.glb" -o -name "*.json.gz" -o -name "*.semantic.json" -o -name "episodes.jsonl" -o -name "results.json" \) 2>/dev/null')" ] ||
  fail "the agent container holds scene, episode or run files"
inside '[ ! -e /data ] && [ ! -e /run/onav ]' || fail "the agent container has /data or /run/onav"
[ "$(docker inspect -f '{{len .Mounts}}' "$agent")" = 0 ] || fail "the agent container has mounts: $(docker inspect -f '{{json .Mounts}}' "$agent")"
# read-only root, a writable /tmp
inside 'touch /usr/local/x 2>/dev/null' && fail "the agent's root file system is writable"
inside 'touch /tmp/x' || fail "the agent's /tmp is not writable"
# privileges and limits
[ "$(inside 'awk "/^CapEff/ {print \$2}" /proc/self/status')" = 0000000000000000 ] || fail "the agent has capabilities"
[ "$(inside 'awk "/^NoNewPrivs/ {print \$2}" /proc/self/status')" = 1 ] || fail "the agent can gain privileges"
[ "$(inside 'id -u')" != 0 ] || fail "the agent runs as root"
[ "$(docker inspect -f '{{.HostConfig.Memory}} {{.HostConfig.NanoCpus}} {{.HostConfig.PidsLimit}}' "$agent")" = "4294967296 1000000000 256" ] ||
  fail "the agent's limits are $(docker inspect -f '{{.HostConfig.Memory}} {{.HostConfig.NanoCpus}} {{.HostConfig.PidsLimit}}' "$agent")"
# the network: the server by name, nothing beyond the evaluation network, no TCP on the server
inside 'getent hosts server >/dev/null' || fail "the agent cannot resolve the server"
gateway="$(docker network inspect -f '{{range .IPAM.Config}}{{.Gateway}}{{end}}' "${project}_evaluation")"
for target in "1.1.1.1/80" "${gateway:-172.17.0.1}/80" "server/22" "server/80" "server/7400" "server/7410"; do
  inside "timeout 3 bash -c '</dev/tcp/${target}' 2>/dev/null" && fail "the agent reached tcp ${target}"
done
# DDS: a challenge-mode session, which carries no semantics (the policy that wants them is refused)
out="$(inside 'ONAV_CONNECT_TIMEOUT=60 onav-agent-entrypoint --checkpoint /agent/policy.ckpt --gt-semantics --max-episodes 1 2>&1' || true)"
grep -q "challenge mode" <<<"$out" || { echo "$out" >&2; fail "no challenge-mode session over DDS"; }
grep -q "sends no semantics" <<<"$out" || { echo "$out" >&2; fail "a challenge-mode session offered semantics"; }
log "isolation checked: no split or run files, read-only root, no capabilities, bounded, no route out, no semantics"
