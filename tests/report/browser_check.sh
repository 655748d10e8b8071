#!/usr/bin/env bash
# Headless-browser check of the HTML reports (docs/report.md): run by ctest as
#   bash browser_check.sh path/to/report_sample
# report_sample writes sample run reports, a benchmark index and two deliberately broken
# reports. Each page is loaded in Debian's chromium (headless); a good page must
#   * print no console line at all (chromium logs every console message, uncaught exception and
#     CSP violation as "...:CONSOLE..."; the report's own script logs only on failure), and
#   * end with <body data-selfcheck="ok N_IMAGES N_PLOTS"> in the dumped DOM, with the counts
#     report_sample printed: the page's self-check saw every <img> decode (naturalWidth > 0) and
#     every svg.odil-plot drawn.
# The broken pages must be rejected, each for its own reason, so the check is shown to fail.
# Exits 77 (ctest: skipped) when chromium is not installed. ODIL_CHROMIUM overrides which
# browser binary is used (a path that does not exist exercises the skip).
set -euo pipefail
SAMPLE="$1"
CHROMIUM="${ODIL_CHROMIUM-$(command -v chromium || command -v chromium-browser || true)}"
if [[ -z "$CHROMIUM" || ! -x "$CHROMIUM" ]]; then
  echo "SKIP: chromium not installed (scripts/install-deps.sh installs it)"
  exit 77
fi
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$SAMPLE" "$WORK/out" > "$WORK/list.txt" || fail "report_sample failed"

source "$(dirname "$0")/browser_lib.bash"

good=0
while read -r kind page images plots; do
  [[ "$kind" == good ]] || continue
  load "$page"
  if [[ -s "$WORK/console.txt" ]]; then
    fail "console output on $page: $(cat "$WORK/console.txt")"
  fi
  state="$(selfcheck)"
  [[ "$state" == "ok $images $plots" ]] || fail "$page: self-check '$state', expected 'ok $images $plots'"
  [[ "$images" -gt 0 && "$plots" -gt 0 ]] || fail "$page: a sample report must have images and plots"
  echo "ok: $(basename "$(dirname "$page")")/$(basename "$page"): $images images, $plots plots, no console output"
  good=$((good + 1))
done < "$WORK/list.txt"
[[ $good -ge 3 ]] || fail "expected at least 3 good sample reports, checked $good"

# Negative controls.
page="$(awk '$1 == "bad-image" {print $2}' "$WORK/list.txt")"
load "$page"
state="$(selfcheck)"
[[ "$state" == "fail: "*"did not decode"* ]] || fail "bad_image.html: self-check '$state', expected a decode failure"
grep -q 'self-check failed' "$WORK/console.txt" || fail "bad_image.html: the self-check did not log its failure"
echo "ok: bad_image.html rejected ($state)"

page="$(awk '$1 == "bad-fetch" {print $2}' "$WORK/list.txt")"
load "$page"
grep -q 'Content Security Policy' "$WORK/console.txt" || fail "bad_fetch.html: no CSP console error: $(cat "$WORK/console.txt")"
[[ "$(selfcheck)" == fail* ]] || fail "bad_fetch.html: self-check '$(selfcheck)', expected a failure"
echo "ok: bad_fetch.html rejected (CSP blocked the external image)"
echo "PASS: $good reports checked in $("$CHROMIUM" --version 2>/dev/null | head -1)"
