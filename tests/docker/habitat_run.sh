#!/usr/bin/env bash
# A Habitat Challenge submission in Docker, as a team has it: the challenge's Dockerfile with
# only its FROM line changed (onav-habitat), agent.py and submission.sh unmodified (the random
# agent of tests/python/submission), through docker/habitat/compose.yaml against
# onav-habitat-env. The run finishes with every episode recorded once, named by the image.
source "$(dirname "$0")/lib.sh"
"$src/docker/stage" python >/dev/null
start=$SECONDS
docker build -q -f "$src/docker/habitat/participant.Dockerfile" --build-arg BASE=onav-base:bookworm -t onav-habitat "$src" >/dev/null
docker build -q -f "$src/docker/habitat/env.Dockerfile" --build-arg BASE=onav-server -t onav-habitat-env "$src" >/dev/null
log "onav-habitat and onav-habitat-env built in $((SECONDS - start)) s ($(docker image inspect -f '{{.Size}}' onav-habitat | awk '{printf "%.0f MB", $1 / 1e6}'), $(docker image inspect -f '{{.Size}}' onav-habitat-env | awk '{printf "%.0f MB", $1 / 1e6}'))"

# the submission folder, as the challenge's repository lays it out
team="$work/team"
mkdir -p "$team/configs"
cp "$src/tests/python/submission/agent.py" "$src/tests/python/submission/submission.sh" "$team/"
cp "$src/tests/python/submission/challenge_objectnav.local.rgbd.yaml" "$team/configs/challenge_objectnav2021.local.rgbd.yaml"
cat >"$team/Objectnav.Dockerfile" <<'DOCKERFILE'
FROM onav-habitat

ADD agent.py agent.py
ADD submission.sh submission.sh
ADD configs/challenge_objectnav2021.local.rgbd.yaml /challenge_objectnav2021.local.rgbd.yaml
ENV AGENT_EVALUATION_TYPE remote

ENV TRACK_CONFIG_FILE "/challenge_objectnav2021.local.rgbd.yaml"

CMD ["/bin/bash", "-c", "source activate habitat && export PYTHONPATH=/evalai-remote-evaluation:$PYTHONPATH && export CHALLENGE_CONFIG_FILE=$TRACK_CONFIG_FILE && bash submission.sh"]
DOCKERFILE
docker build -q -f "$team/Objectnav.Dockerfile" -t team-h/objectnav:v1 "$team" >/dev/null

make_split "$work/data" 5 13
new_run_dir "$work/run"
export ONAV_PARTICIPANT_IMAGE=team-h/objectnav:v1 ONAV_DATA="$work/data" ONAV_SPLIT=objectnav/val/val.json.gz \
  ONAV_RUN_DIR="$work/run" ONAV_HABITAT_REMOTE_SLEEP=3
compose() { docker-compose -f "$src/docker/habitat/compose.yaml" -p "$project" "$@"; }
start=$SECONDS
compose up -d >/dev/null 2>&1 || { compose up -d; fail "compose up"; }
expect_exit_zero env 300
expect_exit_zero participant 60
each_episode_once "$work/run" 5
[ "$(jq -r .identity.entry "$work/run/results.json")" = team-h/objectnav:v1 ] || fail "the run is not named by the image"
# (grep reads a variable: `cmd | grep -q` under pipefail fails when grep exits before cmd ends)
participant_log="$(compose logs --no-color participant 2>&1)"
grep -q "spl: " <<<"$participant_log" || { compose logs --tail 30 >&2; fail "the participant printed no metrics"; }
log "a challenge submission through docker/habitat/compose.yaml: 5 episodes in $((SECONDS - start)) s"
