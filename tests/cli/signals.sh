# Ctrl-C and SIGTERM (issue 23): every command that runs the simulation stops at its next
# check, says so, and leaves nothing half-written: no lock, no staging folder, and a run's
# result.json marked incomplete. The signals are sent once the command says it has started
# (its first progress line), so that they land in the part under test and not in the
# program's start-up. The latency is printed, not asserted (it is a machine's speed); the
# stage each command stopped in is asserted, which the old behaviour failed.
source "$(dirname "$0")/lib.bash"

# wait_for FILE NEEDLE: until FILE holds NEEDLE (at most 120 s).
wait_for() {
  for _ in $(seq 2400); do
    grep -q "$2" "$1" 2> /dev/null && return 0
    sleep 0.05
  done
  fail "'$2' never appeared in $1: $(tail -3 "$1")"
}
# stop_and_time PID SIGNAL: send it and wait for the process (a child of this shell, so not in
# a subshell); its exit status is left in $rc and the seconds it took in $took.
stop_and_time() {
  local t0 t1
  t0=$(date +%s.%N)
  kill -"$2" "$1"
  rc=0
  wait "$1" || rc=$?
  t1=$(date +%s.%N)
  took=$(python3 -c "print(f'{$t1 - $t0:.2f}')")
}
# nothing_left PARENT NAME: no NAME, no .NAME.lock and no .NAME.partial-* in PARENT.
nothing_left() {
  local left
  left=$(cd "$1" && ls -a | grep -E "^(\.)?$2(\.lock|\.partial-.*)?$" || true)
  [ -z "$left" ] || fail "left behind in $1: $left"
}

# 1. odil run, SIGTERM while the world of a 6dof+ trial is built (its first ~2 s after the
#    first progress line: textures, MuJoCo's compiler): the trial ends there.
"$ODIL" demo --task insert_pencil --out "$WORK/demo" > /dev/null 2>&1 || fail "demo"
"$ODIL" run --demo "$WORK/demo" --condition 6dof+ --seed 2 --out "$WORK/run" \
  > "$WORK/run.out" 2> "$WORK/run.err" &
pid=$!
wait_for "$WORK/run.err" "Ctrl-C stops cleanly"
stop_and_time "$pid" TERM
echo "run: exit $rc, $took s after SIGTERM"
[ "$rc" -ne 0 ] || fail "an interrupted run exited 0"
grep -q "odil: error: interrupted" "$WORK/run.err" || fail "run: $(tail -2 "$WORK/run.err")"
python3 - "$WORK/run/result.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
assert r['interrupted'] is True and r['complete'] is False, r
assert r['failure_stage'] == 'setup', r['failure_stage']
assert r['failure_reason'] == 'interrupted while the world was built', r['failure_reason']
PY
[ -z "$(cd "$WORK" && ls -a | grep -E '^\.run\.(lock|partial-)' || true)" ] || fail "run left its lock or staging"

# 2. odil demo, Ctrl-C while its world is built: nothing written.
"$ODIL" demo --task insert_pencil --out "$WORK/demo2" > /dev/null 2> "$WORK/demo.err" &
pid=$!
wait_for "$WORK/demo.err" "task insert_pencil"
stop_and_time "$pid" INT
echo "demo: exit $rc, $took s after SIGINT"
[ "$rc" -ne 0 ] || fail "an interrupted demo exited 0"
grep -q "interrupted (Ctrl-C or SIGTERM) while the world was built; nothing written" "$WORK/demo.err" \
  || fail "demo: $(tail -2 "$WORK/demo.err")"
nothing_left "$WORK" demo2

# 3. odil sim render, SIGTERM while it builds its world, its output folder locked and staged.
"$ODIL" sim render --out "$WORK/render" > /dev/null 2> "$WORK/render.err" &
pid=$!
wait_for "$WORK/render.err" "building scene"
stop_and_time "$pid" TERM
echo "sim render: exit $rc, $took s after SIGTERM"
[ "$rc" -eq 1 ] || fail "an interrupted sim render exited $rc, not 1 (143: killed by the signal)"
grep -q "sim render interrupted (Ctrl-C or SIGTERM); nothing written" "$WORK/render.err" \
  || fail "sim render: $(tail -2 "$WORK/render.err")"
nothing_left "$WORK" render

# 4. bench tasks, SIGTERM to the scheduler alone (a batch system's `kill PID`, not a terminal's
#    Ctrl-C, which reaches every process of the group): it passes the stop on to its trials'
#    processes, which end too, and says how to resume.
"$ODIL" bench tasks --quick --trials 2 --tasks lift_rack --methods odil --out "$WORK/bench" \
  --quiet > /dev/null 2> "$WORK/bench.err" &
pid=$!
for _ in $(seq 2400); do  # Up to 120 s: it records the demo first.
  pgrep -f -- "--out $WORK/bench --trial" > /dev/null && break
  sleep 0.05
done
pgrep -f -- "--out $WORK/bench --trial" > /dev/null || fail "bench tasks started no trial"
stop_and_time "$pid" TERM
echo "bench tasks: exit $rc, $took s after SIGTERM"
[ "$rc" -ne 0 ] || fail "an interrupted bench tasks exited 0"
grep -q "run the same command again to resume" "$WORK/bench.err" || fail "bench: $(tail -2 "$WORK/bench.err")"
if pgrep -f -- "--out $WORK/bench --trial" > /dev/null; then
  fail "trial processes outlived their interrupted scheduler: $(pgrep -af -- "--out $WORK/bench --trial")"
fi
echo ok
