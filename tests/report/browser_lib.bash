# Loading a page in headless chromium (sourced by tests/report/browser_check.sh and
# tests/cli/browser_pages.sh). Needs CHROMIUM (the browser binary), WORK (a scratch folder) and
# fail() defined by the caller.

# load PAGE: dumps the DOM to $WORK/dom.html and the console lines to $WORK/console.txt.
load() {
  local page="$1"
  # A fresh profile per page: no state (cache, crash reports) leaks between loads or runs.
  rm -rf "$WORK/profile"
  timeout 120 "$CHROMIUM" --headless --no-sandbox --disable-gpu --enable-logging=stderr --v=0 \
    --user-data-dir="$WORK/profile" --no-first-run --no-default-browser-check \
    --dump-dom "file://$page" > "$WORK/dom.html" 2> "$WORK/stderr.txt" \
    || fail "chromium exited with an error on $page: $(tail -5 "$WORK/stderr.txt")"
  # chromium's own start-up noise (D-Bus, GPU, sandbox) is not from the page; console messages
  # are exactly the lines tagged CONSOLE.
  grep -E ':CONSOLE[:(]' "$WORK/stderr.txt" > "$WORK/console.txt" || true
  grep -q '</html>' "$WORK/dom.html" || fail "no DOM dumped for $page"
}
selfcheck() { grep -o 'data-selfcheck="[^"]*"' "$WORK/dom.html" | head -1 | sed 's/^data-selfcheck="//; s/"$//'; }

