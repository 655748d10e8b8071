# The HTML pages the commands themselves write (not samples) load in headless chromium with no
# console output and pass their self-check: a benchmark table page (bench kinematics), the
# bench tasks index with its plots, and a trial's own report linked from it. Exit 77 (skipped)
# without chromium.
source "$(dirname "$0")/lib.bash"
CHROMIUM="${ODIL_CHROMIUM-$(command -v chromium || command -v chromium-browser || true)}"
if [[ -z "$CHROMIUM" || ! -x "$CHROMIUM" ]]; then
  echo "SKIP: chromium not installed (scripts/install-deps.sh installs it)"
  exit 77
fi
source "$(dirname "$0")/../report/browser_lib.bash"

check_page() {
  local page="$1" want_images="$2" want_plots="$3"
  [ -s "$page" ] || fail "no page $page"
  load "$page"
  [[ ! -s "$WORK/console.txt" ]] || fail "console output on $page: $(cat "$WORK/console.txt")"
  local state
  state="$(selfcheck)"
  [[ "$state" == ok* ]] || fail "$page: self-check '$state'"
  read -r _ images plots <<< "$state"
  [[ "$images" -ge "$want_images" && "$plots" -ge "$want_plots" ]] \
    || fail "$page: $images images / $plots plots, expected at least $want_images / $want_plots"
  echo "ok: $page ($state)"
}

"$ODIL" bench kinematics --quick --out "$WORK/kin" > /dev/null
check_page "$WORK/kin/report.html" 0 0
grep -q "<table" "$WORK/kin/report.html" || fail "the bench page has no table"

"$ODIL" bench tasks --trials 1 --tasks lift_rack --conditions 4dof --methods fgr_icp \
  --out "$WORK/tasks" --quiet > /dev/null
check_page "$WORK/tasks/report.html" 0 1
trial="$WORK/tasks/trials/lift_rack/4dof/fgr_icp/seed_1/report.html"
grep -q 'trials/lift_rack/4dof/fgr_icp/seed_1/report.html' "$WORK/tasks/report.html" \
  || fail "the index does not link the trial's report"
check_page "$trial" 2 2
echo ok
