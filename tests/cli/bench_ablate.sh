# odil bench ablate (docs/reality-gap.md) on one task and one effect: the realistic world, the
# world without frame age and the ideal world, each its own `bench tasks` folder; the table says
# effect -> success and servo error per method; a rerun resumes; a folder that is not an
# ablation is never written to.
source "$(dirname "$0")/lib.bash"

OUT="$WORK/ablate"
"$ODIL" bench ablate --quick --tasks lift_rack --effects frame_age --methods odil --out "$OUT" \
  > "$WORK/ablate.log" 2> "$WORK/ablate.err" || fail "bench ablate failed: $(tail -5 "$WORK/ablate.err")"
grep -q "What each effect costs (ablation)" "$WORK/ablate.log" || fail "no ablation table printed"
grep -q "^odil bench ablate --out" "$WORK/ablate.log" || fail "the command line is printed"
for v in realistic without_frame_age ideal; do
  [ -s "$OUT/$v/results.json" ] || fail "no benchmark of variant $v"
  [ -s "$OUT/configs/$v.yaml" ] || fail "no config of variant $v"
done
# The variants' configs differ in exactly what they switch off.
grep -q "frame_age: false" "$OUT/configs/without_frame_age.yaml" || fail "frame age still on"
grep -q "kinematic_errors: true" "$OUT/configs/without_frame_age.yaml" || fail "other effects off"
grep -q "kinematic_errors: false" "$OUT/configs/ideal.yaml" || fail "the ideal world has errors"
python3 - "$OUT/results.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
table = r['tables'][0]
rows = table['rows']
assert [row['world'] for row in rows][0].startswith('all effects'), rows
assert len(rows) == 3, rows
for row in rows:
    assert row['ODIL success'] in (0, 100), row  # One trial per cell.
    assert row['ODIL servo error median'] is None or row['ODIL servo error median'] >= 0, row
assert rows[0]['ODIL change'] is None, rows[0]
assert rows[2]['ODIL change'] == rows[2]['ODIL success'] - rows[0]['ODIL success'], rows
print('ablation ok: ' + '; '.join('%s %s%%' % (row['world'], row['ODIL success']) for row in rows))
PY
# A rerun finds every variant's trials done.
"$ODIL" bench ablate --quick --tasks lift_rack --effects frame_age --methods odil --out "$OUT" \
  > /dev/null 2> "$WORK/resume.err" || fail "resume failed"
[ "$(grep -c "1 already done, 0 to run" "$WORK/resume.err")" = 3 ] || fail "resume: $(cat "$WORK/resume.err")"
# Bad input: an unknown effect is named; a folder of someone else's is not written to.
expect_fail "unknown effect 'glare'" "$ODIL" bench ablate --quick --effects glare --out "$WORK/x"
mkdir "$WORK/mine" && echo data > "$WORK/mine/notes.txt"
expect_fail "not an \`odil bench ablate\` folder" "$ODIL" bench ablate --quick --out "$WORK/mine"
[ "$(cat "$WORK/mine/notes.txt")" = data ] && [ "$(ls "$WORK/mine")" = notes.txt ] || fail "a user's folder was touched"
echo "bench ablate ok"
