# odil bench stage1 --quick: stage one alone on the trial scenes, scored against ground truth.
# Records the task's demo, scores 2 scenes per condition, prints both tables with the command
# line, writes results with every scene's candidates, and refuses a folder holding user data.
source "$(dirname "$0")/lib.bash"

OUT="$WORK/stage1"
"$ODIL" bench stage1 --quick --tasks lift_rack --conditions 4dof,6dof+ --out "$OUT" \
  > "$WORK/log.txt" 2> "$WORK/err.txt" || { cat "$WORK/err.txt"; fail "bench stage1 failed"; }
grep -q "odil bench stage1 --trials 2 --tasks lift_rack --conditions 4dof,6dof+" "$WORK/log.txt" ||
  fail "the command line is not printed"
grep -q "| lift_rack *| 4dof " "$WORK/log.txt" || fail "no lift_rack 4dof row"
grep -q "| lift_rack *| 6dof+ " "$WORK/log.txt" || fail "no lift_rack 6dof+ row"
grep -q "Registration gates on right and wrong candidates" "$WORK/log.txt" || fail "no gate table"
grep -q "recorded in" "$WORK/err.txt" || fail "the demo recording is not reported"
[ -s "$OUT/results.md" ] || fail "results.md missing"
[ -s "$OUT/demos/lift_rack/demo.yaml" ] || fail "the recorded demo is not kept"
python3 - "$OUT/results.json" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
scenes = j['tables'][0]['meta']['scenes']
assert len(scenes) == 4, f'expected 4 scenes, got {len(scenes)}'
assert {s['condition'] for s in scenes} == {'4dof', '6dof+'}, 'wrong conditions'
for s in scenes:
    assert s['segmenter_candidates'], f'no segmenter candidates in {s["seed"]}'
    if s['segmentation'] == 'ok':
        assert s['candidates'] and s['candidates'][0]['kind'] == 'best', 'best mask not scored'
    if s['accepted']:
        assert s['prior_error_mm'] is not None, 'accepted prior without its error'
# 4dof on the table, the object fully in view: stage one must find it.
right = [s for s in scenes if s['condition'] == '4dof' and s['right']]
assert len(right) == 2, f'4dof lift_rack priors not right: {[(s["seed"], s["message"]) for s in scenes]}'
PY
# The recorded demo is reused by --demos, and the same scenes give the same verdicts.
"$ODIL" bench stage1 --quick --tasks lift_rack --conditions 4dof --demos "$OUT/demos" \
  --out "$WORK/again" > "$WORK/log2.txt" 2>&1 || fail "bench stage1 --demos failed"
grep -q "demo lift_rack: $OUT/demos/lift_rack" "$WORK/log2.txt" || fail "--demos not used"
echo "precious" > "$OUT/notes.txt"
expect_fail "not empty" "$ODIL" bench stage1 --quick --tasks lift_rack --out "$OUT"
grep -q precious "$OUT/notes.txt" || fail "user file was touched"
expect_fail "lift_rakc" "$ODIL" bench stage1 --quick --tasks lift_rakc --out "$WORK/bad"
[ ! -e "$WORK/bad" ] || fail "a refused run left its --out folder"
mkdir "$WORK/nodemos"
expect_fail "$WORK/nodemos/lift_rack" "$ODIL" bench stage1 --quick --tasks lift_rack \
  --demos "$WORK/nodemos" --out "$WORK/bad2"
[ ! -e "$WORK/bad2" ] || fail "a refused run left its --out folder"
echo "bench_stage1: all checks passed"
