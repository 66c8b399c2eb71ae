#!/usr/bin/env bash
# The leaderboard's HTML page in a real browser (Debian's headless Chromium, driven over the
# W3C WebDriver protocol by chromedriver): onav-leaderboard ranks three real runs of one split
# (tests/data/leaderboard: the starter checkpoint, the random and the forward baselines on the
# CI minival split), the page loads with no console error, shows every entry, and sorts by a
# column when its header is clicked (up, then down on a second click); a screenshot is saved
# beside the test's output (BUILD_DIR/leaderboard-browser/leaderboard.png).
# Usage: leaderboard_browser.sh SOURCE_DIR BUILD_DIR
set -euo pipefail
src="$(realpath "$1")"
build="$(realpath "$2")"
out="$build/leaderboard-browser"
rm -rf "$out"
mkdir -p "$out"
fail() { echo "leaderboard_browser: FAIL: $*" >&2; exit 1; }
for tool in chromium chromedriver curl jq; do
  command -v "$tool" >/dev/null || fail "$tool not found (scripts/setup installs it)"
done

runs="$src/tests/data/leaderboard"
"$build/bin/onav-leaderboard" "$runs/starter" "$runs/random" "$runs/forward" --out "$out/site" >/dev/null

port=$((20000 + $$ % 20000))
chromedriver --port="$port" >"$out/chromedriver.log" 2>&1 &
driver=$!
session=""
cleanup() {
  [ -n "$session" ] && curl -s -X DELETE "http://127.0.0.1:$port/session/$session" >/dev/null || true
  kill "$driver" 2>/dev/null || true
  wait "$driver" 2>/dev/null || true
}
trap cleanup EXIT
for _ in $(seq 1 100); do
  curl -sf "http://127.0.0.1:$port/status" >/dev/null && break
  sleep 0.1
done

# wd METHOD PATH [JSON]: one WebDriver command; prints its "value"; fails on a WebDriver error
wd() {
  local reply
  reply="$(curl -s -X "$1" "http://127.0.0.1:$port$2" -H 'Content-Type: application/json' -d "${3:-{\}}")"
  if [ "$(jq -r 'if (.value | type) == "object" then .value.error // "" else "" end' <<<"$reply")" != "" ]; then
    fail "WebDriver $1 $2: $(jq -c .value <<<"$reply")"
  fi
  jq -c .value <<<"$reply"
}
js() { wd POST "/session/$session/execute/sync" "$(jq -cn --arg s "$1" '{script: $s, args: []}')"; }

capabilities='{"capabilities": {"alwaysMatch": {"browserName": "chrome",
  "goog:chromeOptions": {"binary": "'"$(command -v chromium)"'",
    "args": ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--window-size=1400,600"]},
  "goog:loggingPrefs": {"browser": "ALL"}}}}'
session="$(wd POST /session "$capabilities" | jq -r .sessionId)"
[ -n "$session" ] && [ "$session" != null ] || fail "no WebDriver session"
wd POST "/session/$session/url" "$(jq -cn --arg u "file://$out/site/index.html" '{url: $u}')" >/dev/null

# no console errors (SEVERE entries of the browser log)
errors="$(wd POST "/session/$session/se/log" '{"type": "browser"}' | jq '[.[] | select(.level == "SEVERE")] | length')"
[ "$errors" = 0 ] || fail "$errors console errors: $(wd POST "/session/$session/se/log" '{"type": "browser"}')"

# every entry, ranked by SPL (then success) as the markdown
agents() { js "return Array.from(document.querySelectorAll('#board tbody tr')).map(r => r.cells[1].textContent).join(',')" | jq -r .; }
[ "$(js "return document.querySelectorAll('#board tbody tr').length")" = 3 ] || fail "the page does not show 3 entries"
ranked="$(agents)"
for a in starter random forward; do [[ ",$ranked," == *",$a,"* ]] || fail "$a is not on the page ($ranked)"; done

# a click on SoftSPL's header sorts by it, up; a second click, down
column="$(js "return Array.from(document.querySelectorAll('#board th')).findIndex(h => h.textContent === 'SoftSPL')")"
[ "$column" -ge 0 ] || fail "no SoftSPL column"
header="$(wd POST "/session/$session/element" \
  "$(jq -cn --arg c "#board th:nth-child($((column + 1)))" '{using: "css selector", value: $c}')" | jq -r '.[keys[0]]')"
values() { js "return Array.from(document.querySelectorAll('#board tbody tr')).map(r => parseFloat(r.cells[$column].dataset.sort))"; }
wd POST "/session/$session/element/$header/click" >/dev/null
up="$(values)"
[ "$(jq -c 'sort' <<<"$up")" = "$up" ] || fail "one click did not sort SoftSPL up: $up"
[ "$(agents)" = forward,starter,random ] || fail "sorted up, the order is $(agents)"
wd POST "/session/$session/element/$header/click" >/dev/null
down="$(values)"
[ "$(jq -c 'sort | reverse' <<<"$down")" = "$down" ] || fail "a second click did not sort SoftSPL down: $down"

# success per goal category: a chart with a bar for each entry's categories, each bar titled
# with its entry, category and value; no cell of the table wraps (a ± cell stays one line)
bars="$(js "return document.querySelectorAll('#categories svg rect title').length")"
categories="$(jq '[.[] | .by_category | keys[]] | unique | length' "$out/site/leaderboard.json")"
[ "$bars" -ge "$categories" ] && [ "$categories" -gt 0 ] || fail "the category chart has $bars bars for $categories categories"
[ "$(js "return document.querySelector('#categories svg').getBoundingClientRect().height > 100")" = true ] ||
  fail "the category chart is not drawn"
wrapped="$(js "return Array.from(document.querySelectorAll('#board td')).filter(c => c.getClientRects().length > 1 || c.offsetHeight > 2.2 * parseFloat(getComputedStyle(c).fontSize)).length")"
[ "$wrapped" = 0 ] || fail "$wrapped table cells wrap onto a second line"
wd GET "/session/$session/screenshot" | jq -r . | base64 -d >"$out/leaderboard.png"
[ -s "$out/leaderboard.png" ] || fail "no screenshot"
echo "leaderboard_browser: 3 entries, no console errors, SoftSPL sorted up ($up) and down ($down), $bars category bars, no cell wrapped; screenshot $out/leaderboard.png"
