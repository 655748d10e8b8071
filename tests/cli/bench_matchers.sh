# odil bench matchers --quick: the Table I protocol on rendered data prints its three tables with
# the command line, writes results.md / results.json with parseable numbers, and rejects bad input.
source "$(dirname "$0")/lib.bash"

OUT="$WORK/bench"
"$ODIL" bench matchers --quick --out "$OUT" > "$WORK/log.txt" 2> "$WORK/progress.txt"
grep -q "odil bench matchers --quick" "$WORK/log.txt" || fail "the command line is not printed"
for row in "SIFT+MNN/ratio" "ORB+MNN/ratio" "AKAZE+MNN/ratio"; do
  [ "$(grep -c "| $row " "$WORK/log.txt")" -ge 4 ] ||
    fail "expected $row with and without RANSAC in the accuracy and timing tables"
done
for scene in "alone" "2 other objects" "2 other + 1 similar"; do
  grep -q "| $scene " "$WORK/log.txt" || fail "no segmentation row '$scene'"
done
grep -q "\[bench matchers\] object 2/2" "$WORK/progress.txt" || fail "no progress lines on stderr"
[ -s "$OUT/results.md" ] || fail "results.md missing"
[ -s "$OUT/results.json" ] || fail "results.json missing"
python3 - "$OUT/results.json" <<'PY'
import json, math, sys
j = json.load(open(sys.argv[1]))
acc, timing, seg = j['tables']
assert len(acc['rows']) == 6, 'six method rows expected'
for row in acc['rows']:
    # Every metric is a number (the quick run has CRE and SSE viewpoints), errors are >= 0, a
    # coefficient of variation is >= 0 and a failure rate a percentage.
    for key in ('t ME', 't CRE', 't SSE', 'r ME', 'r CRE', 'r SSE', 't CV', 'r CV', 'FPS'):
        v = row[key]
        assert isinstance(v, (int, float)) and math.isfinite(v) and v >= 0, (key, row)
    assert 0 <= row['fail'] <= 100, row
    assert row['estimates'] > 0, row
    # Failures are not dropped: a viewpoint's estimates are all counted.
assert len({r['estimates'] for r in acc['rows']}) == 1, 'every row must count the same estimates'
assert len(timing['rows']) == 6
for row in timing['rows']:
    for key in ('features', 'matching', 'lifting', 'RANSAC/Kabsch', 'total cpu', 'total wall'):
        assert isinstance(row[key], (int, float)) and row[key] >= 0, (key, row)
    assert row['total cpu'] >= row['features'], row
assert len(seg['rows']) == 3
for row in seg['rows']:
    assert row['trials'] >= 1 and 0 <= row['IoU mean'] <= 1 and 0 <= row['ok'] <= 100, row
meta = acc['meta']
assert meta['objects'] == 2 and meta['images_per_viewpoint'] == 3, meta
assert sum(v['close_region'] for v in meta['viewpoints']) >= 1, 'no close-region viewpoint'
assert meta['viewpoints'][0]['name'] == 'bottleneck'
PY

# Bad input: one-line errors, nothing computed.
expect_fail "--images" "$ODIL" bench matchers --quick --images 1
expect_fail "--objects" "$ODIL" bench matchers --quick --objects 0
expect_fail "--objects" "$ODIL" bench matchers --quick --objects many
echo "precious" > "$OUT/notes.txt"
expect_fail "not empty" "$ODIL" bench matchers --quick --out "$OUT"
grep -q precious "$OUT/notes.txt" || fail "user file was touched"
echo "bench_matchers: all checks passed"
