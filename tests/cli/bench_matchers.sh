# odil bench matchers --quick: the Table I protocol on rendered data prints its three tables with
# the command line, writes results.md / results.json with parseable numbers, and rejects bad input.
source "$(dirname "$0")/lib.bash"

# The learned rows (XFeat + MNN / LighterGlue) run when the user's weights are next to the
# repository, as the unit tests look for them; otherwise the table must say why they are missing.
MODELS="$(cd "$(dirname "$0")/../.." && pwd)/../shared/models"
LEARNED=()
ROWS=7
if [ -f "$MODELS/xfeat_backbone_640x640.onnx" ] && [ -f "$MODELS/lighterglue_L3.onnx" ]; then
  LEARNED=(--weights-dir "$MODELS")
  ROWS=11
else
  echo "bench_matchers: $MODELS has no XFeat / LighterGlue weights; learned rows not checked"
fi

OUT="$WORK/bench"
"$ODIL" bench matchers --quick "${LEARNED[@]}" --out "$OUT" > "$WORK/log.txt" \
  2> "$WORK/progress.txt"
grep -q "odil bench matchers --quick" "$WORK/log.txt" || fail "the command line is not printed"
# Progress on stderr: not a terminal, so plain lines (no carriage returns) with done/total,
# elapsed and ETA, the last one complete.
grep -q $'\r' "$WORK/progress.txt" && fail "progress into a file has carriage returns"
grep -Eq '^\[bench matchers\] [0-9]+/[0-9]+ images, elapsed [0-9].*, ETA ' "$WORK/progress.txt" ||
  fail "no progress line with done/total, elapsed and ETA: $(head -3 "$WORK/progress.txt")"
last=$(grep -Eo '^\[bench matchers\] [0-9]+/[0-9]+ images' "$WORK/progress.txt" | tail -1 | grep -Eo '[0-9]+/[0-9]+')
[ "${last%/*}" = "${last#*/}" ] || fail "the last progress line is not complete: $last"
ROW_NAMES=("SIFT+MNN/ratio" "ORB+MNN/ratio" "AKAZE+MNN/ratio")
if [ "$ROWS" = 11 ]; then
  ROW_NAMES+=("XFeat+MNN" "XFeat+LighterGlue")
  grep -q -- "--weights-dir" "$WORK/log.txt" || fail "--weights-dir missing from the command"
else
  grep -q "rows omitted: no --weights-dir" "$WORK/log.txt" ||
    fail "the table does not say why the learned rows are missing"
fi
for row in "${ROW_NAMES[@]}"; do
  [ "$(grep -c "| $row " "$WORK/log.txt")" -ge 4 ] ||
    fail "expected $row with and without RANSAC in the accuracy and timing tables"
done
for scene in "alone" "2 other objects" "2 other + 1 similar"; do
  grep -q "| $scene " "$WORK/log.txt" || fail "no segmentation row '$scene'"
done
grep -q " | object 2/2 (" "$WORK/progress.txt" || fail "no per-object progress on stderr"
[ -s "$OUT/results.md" ] || fail "results.md missing"
[ -s "$OUT/results.json" ] || fail "results.json missing"
python3 - "$OUT/results.json" "$ROWS" <<'PY'
import json, math, sys
j = json.load(open(sys.argv[1]))
rows = int(sys.argv[2])
acc, timing, seg = j['tables']
assert len(acc['rows']) == rows, f'{rows} method rows expected'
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
assert len(timing['rows']) == rows
for row in timing['rows']:
    for key in ('features', 'matching', 'lifting', 'RANSAC/Kabsch', 'total cpu', 'total wall'):
        assert isinstance(row[key], (int, float)) and row[key] >= 0, (key, row)
    assert row['total cpu'] >= row['features'], row
# The rows of one detector share one extraction per image and each counts all of it, so their
# feature times are identical (SIFT: 2 rows; XFeat: 4 rows, MNN and LighterGlue).
by_detector = {}
for row in timing['rows']:
    by_detector.setdefault(row['method'].split('+')[0], set()).add(row['features'])
for detector, values in by_detector.items():
    assert len(values) == 1, (detector, values)
if rows == 11:
    t = {(r['method'], r['RANSAC+weights']): r for r in timing['rows']}
    for ransac in ('yes', 'no (paper)'):
        glue, mnn = t[('XFeat+LighterGlue', ransac)], t[('XFeat+MNN', ransac)]
        # A transformer over hundreds of keypoints costs far more than a dot-product MNN.
        assert glue['matching'] > 5 * mnn['matching'], (glue, mnn)
        assert glue['features'] > 0, glue
# The wrist geometric measurement's row (issue 21): refines a guess 1 cm / 3 deg off, so at the
# bottleneck its mean error is below the guess's.
shape = [r for r in acc['rows'] if r['method'].startswith('Shape+outline')]
assert len(shape) == 1 and shape[0]['RANSAC+weights'] == 'n/a', shape
assert shape[0]['fail'] < 100 and shape[0]['t SSE'] < 1.0, shape[0]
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
# A weights folder without the models: refused before anything is rendered, naming the file.
expect_fail "--weights-dir: FeatureOptions.weights_dir: $WORK/no_models/xfeat_backbone_640x640.onnx" \
  "$ODIL" bench matchers --quick --weights-dir "$WORK/no_models"
echo "precious" > "$OUT/notes.txt"
expect_fail "not empty" "$ODIL" bench matchers --quick --out "$OUT"
grep -q precious "$OUT/notes.txt" || fail "user file was touched"
echo "bench_matchers: all checks passed"
