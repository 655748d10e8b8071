# A user's own task with a plain object (issue 21's goal; docs/examples/jar_lid): a Stabilize-Act
# task file and two object files outside assets/, one colour and no print. The demo is recorded
# and a trial succeeds with no change to the code, although the wrist camera finds fewer
# feature matches on the jar than stage 2 needs in every control period: the servo runs on the
# jar's shape. Without the geometric measurement the same trial fails, and says why.
source "$(dirname "$0")/lib.bash"
TASK="$(cd "$(dirname "$0")/../../docs/examples/jar_lid" && pwd)/jar_lid.yaml"

"$ODIL" demo --task-file "$TASK" --out "$WORK/demo" --quiet > "$WORK/demo.log"
grep -q "paradigm: stabilize-act" "$WORK/demo/demo.yaml" || fail "the demo is not stabilize-act"
grep -q "task predicate on the demo: achieved" "$WORK/demo.log" || fail "the demo's verdict: $(cat "$WORK/demo.log")"

"$ODIL" run --demo "$WORK/demo" --task-file "$TASK" --out "$WORK/run" --seed 1 --quiet > /dev/null || true
python3 - "$WORK/run" <<'PY'
import csv, json, sys
run = sys.argv[1]
r = json.load(open(run + '/result.json'))
assert r['task'] == 'jar_lid' and r['complete'], r
assert r['success'], (r['failure_stage'], r['failure_reason'])
assert r['servo']['converged'] and r['servo']['final_error_mm'] <= 2.0, r['servo']
steps = list(csv.DictReader(open(run + '/steps.csv')))
most_matches = max(int(s['wrist_matches']) for s in steps)
geometric = sum(1 for s in steps if int(s['geometry_dofs']) > 0)
# Stage 2 needs 15 feature inliers (servo.stage2_min_inliers); the jar never offers that many.
assert most_matches < 15, most_matches
assert geometric >= 10, geometric
print('plain jar ok: servo %.2f mm, %d geometric steps, at most %d feature matches'
      % (r['servo']['final_error_mm'], geometric, most_matches))
PY

printf 'servo:\n  use_geometry: false\n' > "$WORK/no_geometry.yaml"
"$ODIL" run --demo "$WORK/demo" --task-file "$TASK" --config "$WORK/no_geometry.yaml" --out "$WORK/run_features" \
  --seed 1 --quiet > /dev/null || true
python3 - "$WORK/run_features/result.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
assert r['complete'] and not r['success'], r
assert r['failure_stage'] == 'servo', (r['failure_stage'], r['failure_reason'])
assert 'feature matches on the task object' in r['failure_reason'], r['failure_reason']
print('features only: fails as expected:', r['failure_reason'][-90:])
PY
echo ok
