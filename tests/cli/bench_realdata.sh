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
# Each detector with and without RANSAC; SIFT once more at full resolution.
for row in "SIFT+MNN/ratio:3" "ORB+MNN/ratio:2" "AKAZE+MNN/ratio:2"; do
  [ "$(grep -c "| ${row%:*} " "$WORK/log.txt")" -eq "${row#*:}" ] || fail "expected ${row#*:} ${row%:*} rows"
done
grep -q "pair 8/8" "$WORK/progress.txt" || fail "no progress lines on stderr"
[ -s "$OUT/results.md" ] && [ -s "$OUT/results.json" ] || fail "results files missing"
python3 - "$OUT/results.json" <<'PY'
import json, math, sys
j = json.load(open(sys.argv[1]))
stage2, stage3 = j['tables']
assert len(stage2['rows']) == 7 and len(stage3['rows']) == 3
for row in stage2['rows'] + stage3['rows']:
    # Every estimate costs some CPU time, and the percentiles are ordered.
    assert 0 < row['cpu median'] <= row['cpu p99'], row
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
sift = [r for r in stage2['rows'] if r['method'] == 'SIFT+MNN/ratio' and r['RANSAC+weights'] == 'yes']
assert [r['scale, features'] for r in sift] == ['0.5 x, 500', '1 x, 2000'], sift
for r in sift:
    assert r['fail'] == 0 and r['r median'] < 3.0 and r['t median'] < 50.0, r
# Four times the pixels and features cost more CPU time.
assert sift[1]['cpu median'] > sift[0]['cpu median'], sift
PY
echo "bench_realdata: all checks passed"
