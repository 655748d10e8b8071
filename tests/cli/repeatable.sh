# One seed, one result, idle or loaded (docs/config.md, "Reproducibility"): the same ODIL trial
# (lift_rack, 4dof+, so that stage one and the periodic global re-check run Open3D's
# registration) is run twice, once on an idle machine and once with every core kept busy by
# spinning processes this test starts and stops. The two result.json files must agree on
# everything but the wall and compute times: success, failure stage and reason, the servo's
# stages and final errors, the adaptation and the evaluator's measurements, bit for bit.
source "$(dirname "$0")/lib.bash"

DEMO="$WORK/demo"
"$ODIL" demo --task lift_rack --out "$DEMO" --quiet > "$WORK/demo.log"

run_trial() {  # run_trial OUT
  "$ODIL" run --demo "$DEMO" --out "$1" --seed 3 --condition 4dof+ --quiet > "$1.log" 2>&1 ||
    true  # A failed trial is a result too; both runs must fail alike.
  [ -s "$1/result.json" ] || fail "no result.json in $1: $(cat "$1.log")"
}

run_trial "$WORK/idle"

# Busy loops on every core, and one more, for the whole second run.
SPINNERS=()
stop_spinners() { for p in "${SPINNERS[@]}"; do kill "$p" 2>/dev/null || true; done; }
trap 'stop_spinners; rm -rf "$WORK"' EXIT
for _ in $(seq 0 "$(nproc)"); do
  bash -c 'while :; do :; done' &
  SPINNERS+=("$!")
done
run_trial "$WORK/loaded"
stop_spinners

python3 - "$WORK/idle/result.json" "$WORK/loaded/result.json" "$WORK/idle/steps.csv" <<'PY'
import csv, json, sys
idle, loaded = (json.load(open(p)) for p in sys.argv[1:3])
# Wall and compute times are reports of the machine, not of the trial.
TIMING = {'wall_s', 'compute_time'}

def differences(a, b, path=''):
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k in TIMING:
                continue
            if k not in a or k not in b:
                yield path + '.' + k, 'present in one run only'
            else:
                yield from differences(a[k], b[k], path + '.' + k)
    elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b)):
            yield from differences(x, y, '%s[%d]' % (path, i))
    elif a != b or type(a) != type(b):
        yield path, '%r (idle) vs %r (loaded)' % (a, b)

# The issue's minimum, checked by name so that a failure says which one.
for key in ('success', 'failure_stage', 'failure_reason'):
    assert idle.get(key) == loaded.get(key), (key, idle.get(key), loaded.get(key))
for key in ('final_error_mm', 'final_error_deg'):
    a, b = idle['servo'].get(key), loaded['servo'].get(key)
    assert (a is None) == (b is None) and (a is None or abs(a - b) <= 1e-9), (key, a, b)
# And everything else, exactly.
diff = list(differences(idle, loaded))
assert not diff, '%d fields differ, e.g.\n%s' % (len(diff), '\n'.join('%s: %s' % d for d in diff[:10]))
# The trial did exercise the global registration more than once (stage 1 and a re-check).
steps = list(csv.DictReader(open(sys.argv[3])))
global_steps = sum(1 for s in steps if float(s['global_ms']) > 0)
assert global_steps >= 2, global_steps
print('idle and loaded runs agree: success %s, servo %.12f mm / %.12f deg, %d global registrations; '
      'wall %.1f s idle, %.1f s loaded' % (
          idle['success'], idle['servo']['final_error_mm'], idle['servo']['final_error_deg'],
          global_steps, idle['wall_s'], loaded['wall_s']))
PY
echo ok
