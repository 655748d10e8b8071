# odil bench realdata: stage two (and stage three's rotation) on real RGB-D pairs of
# visp-rbt-apriltag against its AprilTag ground truth. Skips when the data is absent; the
# missing-data error is checked either way.
source "$(dirname "$0")/lib.bash"
REPO="$(cd "$(dirname "$0")/../.." && pwd)"

expect_fail "--data" "$ODIL" bench realdata --data "$WORK/no-such-folder" --pairs 2
mkdir -p "$WORK/empty"
expect_fail "cam.json" "$ODIL" bench realdata --data "$WORK/empty" --pairs 2
expect_fail "--pairs" "$ODIL" bench realdata --data "$WORK/empty" --pairs 0

DATA="$REPO/../shared/data/visp-rbt-apriltag"
if [ ! -d "$DATA" ]; then
  echo "bench_realdata: $DATA absent, skipped (only the error checks ran)"
  exit 0
fi
OUT="$WORK/bench"
"$ODIL" bench realdata --data "$DATA" --pairs 8 --out "$OUT" > "$WORK/log.txt" 2> "$WORK/progress.txt"
grep -q "odil bench realdata --data" "$WORK/log.txt" || fail "the command line is not printed"
for row in "SIFT+MNN/ratio" "ORB+MNN/ratio" "AKAZE+MNN/ratio"; do
  [ "$(grep -c "| $row " "$WORK/log.txt")" -eq 2 ] || fail "expected two $row rows"
done
grep -q "pair 8/8" "$WORK/progress.txt" || fail "no progress lines on stderr"
[ -s "$OUT/results.md" ] && [ -s "$OUT/results.json" ] || fail "results files missing"
python3 - "$OUT/results.json" <<'PY'
import json, math, sys
j = json.load(open(sys.argv[1]))
stage2, stage3 = j['tables']
assert len(stage2['rows']) == 6 and len(stage3['rows']) == 3
for row in stage2['rows']:
    assert row['pairs'] == 8 and 0 <= row['fail'] <= 100, row
    for key in ('t median', 't p90', 't max', 'r median', 'r p90', 'r max'):
        assert isinstance(row[key], (int, float)) and math.isfinite(row[key]) and row[key] >= 0, (key, row)
    assert row['t median'] <= row['t p90'] <= row['t max'], row
    assert row['r median'] <= row['r p90'] <= row['r max'], row
for row in stage3['rows']:
    assert row['pairs'] == 8 and row['r median'] <= row['r max'], row
# SIFT with RANSAC on real pairs a few cm apart: errors of a few cm / deg at most (the tag poses
# are themselves uncertain at ~1 deg, docs/bench-matchers.md); an inverted or mis-scaled
# estimate would be off by the whole motion (up to 11 cm / 9 deg on these pairs).
sift = [r for r in stage2['rows'] if r['method'] == 'SIFT+MNN/ratio' and r['RANSAC+weights'] == 'yes'][0]
assert sift['fail'] == 0 and sift['r median'] < 3.0 and sift['t median'] < 50.0, sift
PY
echo "bench_realdata: all checks passed"
