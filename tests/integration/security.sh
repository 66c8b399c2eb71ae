#!/usr/bin/env bash
# DDS Security against hostile participants (issue 13; docs/SECURITY.md). onav-security mints a
# CA, the server's identity and agents alice, bob, carol (expired) and dave (revoked); a secure
# onav-server serves alice's onav-agent while security_probe (Cyclone's C API, no onav code)
# tries, as a plain participant, as bob, as bob with permissions signed by a CA of his own and
# as mallory with an identity of her own, to read, write and forge. A plain server and agent
# first show that the probe does see traffic where there is no security.
# Usage: security.sh SOURCE_DIR BUILD_DIR
set -euo pipefail
src="$(realpath "$1")"
build="$(realpath "$2")"
work="$build/security-test"
rm -rf "$work"
mkdir -p "$work"
bin="$build/bin"
probe="$build/tests/security_probe"
fail() { echo "security: FAIL: $*" >&2; exit 1; }
export CYCLONEDDS_URI="file://$src/docker/dds/cyclonedds.xml"
pids=()
trap 'for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done' EXIT

# ---- identities
sec="$work/sec"
"$bin/onav-security" init "$sec" >/dev/null
for a in alice bob dave; do "$bin/onav-security" add-agent "$sec" "$a" >/dev/null; done
"$bin/onav-security" add-agent "$sec" carol --not-before 20200101000000Z --not-after 20210101000000Z >/dev/null
"$bin/onav-security" revoke "$sec" dave >/dev/null
# bad input is named
out="$("$bin/onav-security" add-agent "$sec" bob 2>&1)" && fail "a second bob was minted"
grep -q "exists already" <<<"$out" || fail "a second bob: $out"
out="$("$bin/onav-security" add-agent "$sec" 'a.b' 2>&1)" && fail "a dotted name was minted"
grep -q "identity name 'a.b'" <<<"$out" || fail "a dotted name: $out"
# a forger: bob's identity with permissions for everything, signed by a CA of his own; mallory:
# an identity, governance and permissions all from a CA of her own
fake="$work/fake"
mkdir -p "$fake"
openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -keyout "$fake/ca.key" \
  -out "$fake/ca.pem" -days 30 -subj "/O=onav/CN=onav evaluation CA" 2>/dev/null
sed -e 's|<partition>[^<]*</partition>|<partition>*</partition>|g' -e 's|<topic>[^<]*</topic>|<topic>*</topic>|g' \
  "$sec/agents/bob/permissions.xml" >"$fake/bob-permissions.xml"
openssl smime -sign -text -in "$fake/bob-permissions.xml" -out "$fake/bob-permissions.p7s" \
  -signer "$fake/ca.pem" -inkey "$fake/ca.key"
openssl smime -sign -text -in "$sec/governance.xml" -out "$fake/governance.p7s" -signer "$fake/ca.pem" -inkey "$fake/ca.key"
openssl req -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -keyout "$fake/mallory.key" \
  -out "$fake/mallory.csr" -subj "/CN=mallory" 2>/dev/null
openssl x509 -req -in "$fake/mallory.csr" -CA "$fake/ca.pem" -CAkey "$fake/ca.key" -CAcreateserial \
  -out "$fake/mallory.pem" -days 30 2>/dev/null
sed -e 's|CN=bob|CN=mallory|' -e 's|name="bob"|name="mallory"|' "$fake/bob-permissions.xml" >"$fake/mallory-permissions.xml"
openssl smime -sign -text -in "$fake/mallory-permissions.xml" -out "$fake/mallory-permissions.p7s" \
  -signer "$fake/ca.pem" -inkey "$fake/ca.key"

as() {  # the probe's security arguments for an agent of the organiser's
  local d="$sec/agents/$1"
  echo --identity-ca "$d/identity_ca.pem" --cert "$d/identity.pem" --key "$d/identity.key" \
    --permissions-ca "$d/identity_ca.pem" --governance "$d/governance.p7s" --permissions "$d/permissions.p7s"
}
forged_bob=(--identity-ca "$sec/agents/bob/identity_ca.pem" --cert "$sec/agents/bob/identity.pem"
  --key "$sec/agents/bob/identity.key" --permissions-ca "$fake/ca.pem" --governance "$fake/governance.p7s"
  --permissions "$fake/bob-permissions.p7s")
mallory=(--identity-ca "$fake/ca.pem" --cert "$fake/mallory.pem" --key "$fake/mallory.key"
  --permissions-ca "$fake/ca.pem" --governance "$fake/governance.p7s" --permissions "$fake/mallory-permissions.p7s")
field() { jq -r ".$2" <<<"$1"; }

# ---- the split
"$bin/onav-dataset" split --out "$work/split" --train-scenes 0 --val-scenes 1 --test-scenes 0 \
  --episodes-per-scene 4 --seed 8 >"$work/split.log" 2>&1 || { cat "$work/split.log"; fail "split"; }
split=(--split "$work/split/objectnav/val/val.json.gz" --scenes "$work/split/scenes" --mode challenge)

# a listener beside one episode of an agent: the probe's JSON line
listen_during_episode() {  # DOMAIN AGENT_ARGS... -- PROBE_ARGS...
  local domain="$1"; shift
  local agent_args=() probe_args=()
  while [ "$1" != "--" ]; do agent_args+=("$1"); shift; done
  shift
  probe_args=("$@")
  "$probe" listen "$domain" --seconds 4 "${probe_args[@]}" >"$work/listen.json" &
  local listener=$!
  sleep 0.5
  "$bin/onav-agent" play --baseline forward --domain "$domain" --max-episodes 1 --quiet --connect-timeout 20 \
    "${agent_args[@]}" >>"$work/agents.log" 2>&1 || fail "the agent (${agent_args[*]}) failed: $(tail -2 "$work/agents.log")"
  wait "$listener"
  cat "$work/listen.json"
}

# ---- control: without security the probe reads everything
plain_domain=$((100 + $$ % 40))
"$bin/onav-server" "${split[@]}" --out "$work/plain-run" --domain "$plain_domain" --serve-forever \
  2>"$work/plain-server.log" &
pids+=($!)
got="$(listen_during_episode "$plain_domain" --)"
[ "$(field "$got" samples)" -gt 0 ] && [ "$(field "$got" discovered)" -gt 0 ] ||
  fail "control: a plain listener beside a plain server read nothing ($got): the probe sees nothing anywhere"
echo "security: control: a plain participant reads $(field "$got" samples) samples of a plain evaluation"
kill "${pids[-1]}"

# ---- the secure server
domain=$((140 + $$ % 40))
"$bin/onav-server" "${split[@]}" --out "$work/run" --domain "$domain" --security "$sec" --serve-forever \
  2>"$work/server.log" &
server=$!
pids+=($server)

# an unauthenticated participant discovers nothing and reads nothing
got="$(listen_during_episode "$domain" --security "$sec/agents/alice" --name claimed-name --)"
[ "$(field "$got" created)" = true ] || fail "plain listener: $got"
[ "$(field "$got" samples)" = 0 ] && [ "$(field "$got" matched)" = 0 ] && [ "$(field "$got" discovered)" = 0 ] ||
  fail "an unauthenticated participant saw the secure evaluation: $got"
# bob, authenticated, cannot read alice's replies or the request topic, nor write as alice or as the server
for attempt in "listen" "reader onav.objectnav.alice.*" "reader onav.objectnav.*" \
  "writer onav.objectnav.request.alice.1 alice.1" "reply-writer onav.objectnav.alice.1"; do
  # shellcheck disable=SC2086
  got="$("$probe" ${attempt%% *} "$domain" $( [ "${attempt#* }" != "$attempt" ] && echo "${attempt#* }") \
    --seconds 1 $(as bob))"
  [ "$(field "$got" participant)" = true ] || fail "bob did not join ($attempt): $got"
  [ "$(field "$got" created)" = false ] && grep -q "Not Allowed By Security" <<<"$(field "$got" error)" ||
    fail "bob was allowed: $attempt: $got"
done
# ... and a hello with alice's key from bob's own partition is not taken, bob's own is
got="$("$probe" writer "$domain" onav.objectnav.request.bob.1 alice.1 --seconds 3 $(as bob))"
[ "$(field "$got" matched)" = 1 ] && [ "$(field "$got" answered)" = 0 ] || fail "bob as alice: $got"
got="$("$probe" writer "$domain" onav.objectnav.request.bob.2 bob.2 --seconds 6 $(as bob))"
[ "$(field "$got" matched)" = 1 ] && [ "$(field "$got" answered)" = 1 ] || fail "bob as bob was not answered: $got"
# bob with permissions of his own CA, and mallory with an identity of her own: nothing matches
got="$(listen_during_episode "$domain" --security "$sec/agents/alice" -- "${forged_bob[@]}")"
[ "$(field "$got" created)" = true ] && [ "$(field "$got" matched)" = 0 ] && [ "$(field "$got" samples)" = 0 ] ||
  fail "bob's forged permissions were taken: $got"
got="$(listen_during_episode "$domain" --security "$sec/agents/alice" -- "${mallory[@]}")"
[ "$(field "$got" created)" = true ] && [ "$(field "$got" matched)" = 0 ] && [ "$(field "$got" samples)" = 0 ] ||
  fail "mallory's own identity was taken: $got"
echo "security: unauthenticated, forged and other identities read nothing, write nothing as alice"

# expired and revoked identities are refused, each with a clear line
out="$("$bin/onav-agent" play --baseline forward --domain "$domain" --security "$sec/agents/carol" 2>&1)" &&
  fail "carol's expired identity played"
grep -q "identity.pem: expired on 2021-01-01 00:00:00 UTC" <<<"$out" || fail "carol: $out"
out="$("$bin/onav-agent" play --baseline forward --domain "$domain" --security "$sec/agents/dave" \
  --connect-timeout 4 2>&1)" && fail "dave's revoked identity played"
grep -q "With DDS Security as 'dave'" <<<"$out" || fail "dave: $out"
out="$("$bin/onav-agent" play --baseline forward --domain "$domain" --connect-timeout 3 2>&1)" &&
  fail "a plain agent played against the secure server"
revoked=$(grep -c "certificate revoked; subject: /CN=dave" "$work/server.log" || true)
[ "$revoked" -ge 1 ] && [ "$revoked" -le 2 ] ||
  fail "the server logged dave's refused handshakes $revoked times (want one line, repeats summarised)"
echo "security: an expired identity refused at the agent, a revoked one at the server ($revoked log line)"

# alice plays the rest; the results credit her identity, not the name she claimed
"$bin/onav-agent" play --baseline forward --domain "$domain" --security "$sec/agents/alice" --name claimed-name \
  --quiet >>"$work/agents.log" 2>&1 || fail "alice's last episodes: $(tail -2 "$work/agents.log")"
kill -INT "$server"
wait "$server" || true
grep -q "1 identity mismatches" "$work/server.log" || fail "the server did not count bob's hello as alice: $(tail -1 "$work/server.log")"
agents="$(jq -sc "[.[] | .agent] | unique" "$work/run/episodes.jsonl")"
[ "$agents" = '["alice"]' ] || fail "the journal credits $agents, not alice alone"
echo "security: alice's 4 episodes recorded as hers; bob's hello as alice counted and dropped"
