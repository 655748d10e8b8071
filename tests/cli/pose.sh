# odil pose: the stage-two relative pose between two RGB-D frames as JSON. Frames come from
# `odil sim render` of scenes in which the box moved by a known amount (the wrist camera stays at
# home), so the expected pose follows from ground_truth.json; plus a real pair of
# visp-rbt-apriltag when the data is present, and the bad-input errors.
source "$(dirname "$0")/lib.bash"
REPO="$(cd "$(dirname "$0")/../.." && pwd)"

# The default scene, and copies with the box slid + turned, and with the box gone.
SCENES="$WORK/scenes"
mkdir -p "$SCENES"
sed 's|pose: {xyz: \[0.42, -0.15, 0.0\], rpy: \[0, 0, 0.4\]}|pose: {xyz: [0.45, -0.13, 0.0], rpy: [0, 0, 0.55]}|' \
  "$REPO/assets/scenes/default.yaml" > "$SCENES/moved.yaml"
grep -q "0.45, -0.13" "$SCENES/moved.yaml" || fail "could not edit the default scene (did it change?)"
grep -v "name: box," "$REPO/assets/scenes/default.yaml" > "$SCENES/nobox.yaml"
"$ODIL" sim render --seed 1 --out "$WORK/a" > /dev/null
"$ODIL" sim render --seed 2 --scene "$SCENES/moved.yaml" --out "$WORK/b" > /dev/null
"$ODIL" sim render --seed 3 --scene "$SCENES/nobox.yaml" --out "$WORK/c" > /dev/null
K=$(python3 -c "
import json; c = [c for c in json.load(open('$WORK/a/cameras.json'))['cameras'] if c['role'] == 'wrist'][0]['intrinsics']
print('%r,%r,%r,%r' % (c['fx'], c['fy'], c['cx'], c['cy']))")

# 1. The moved box, seen by the static wrist camera with the box's demo mask (unidirectional
#    filtering): the estimate is the box's motion in the camera frame.
for feature in sift orb akaze; do
  "$ODIL" pose --rgb0 "$WORK/a/wrist_rgb.png" --depth0 "$WORK/a/wrist_depth.png" \
    --mask0 "$WORK/a/wrist_mask.png" --rgb1 "$WORK/b/wrist_rgb.png" \
    --depth1 "$WORK/b/wrist_depth.png" --intrinsics "$K" --feature "$feature" > "$WORK/pose_$feature.json"
  python3 - "$WORK/a/ground_truth.json" "$WORK/b/ground_truth.json" "$WORK/pose_$feature.json" <<'PY'
import json, math, sys
def mat(p): return p['matrix']
def mul(a, b): return [[sum(a[i][k] * b[k][j] for k in range(4)) for j in range(4)] for i in range(4)]
def inv(t):
    r = [[t[j][i] for j in range(3)] for i in range(3)]
    p = [-sum(r[i][k] * t[k][3] for k in range(3)) for i in range(3)]
    return [r[0] + [p[0]], r[1] + [p[1]], r[2] + [p[2]], [0, 0, 0, 1]]
def truth(path):
    j = json.load(open(path))
    X_RC = mat([c for c in j['cameras'] if c['name'] == 'wrist'][0]['X_RC'])
    X_RO = mat([o for o in j['objects'] if o['name'] == 'box'][0]['X_RO'])
    return X_RC, X_RO
(X_RC0, X_RO0), (X_RC1, X_RO1) = truth(sys.argv[1]), truth(sys.argv[2])
# p_C1 = X_C1C0 p_C0 for points on the box: X_C1C0 = X_RC1^-1 X_RO1 X_RO0^-1 X_RC0.
expected = mul(mul(inv(X_RC1), X_RO1), mul(inv(X_RO0), X_RC0))
out = json.load(open(sys.argv[3]))
assert out['format'] == 'odil.pose' and out['status'] == 'kOk' and out['ok'], out['status']
got = out['X_C1C0']['matrix']
assert len(got) == 4 and all(len(r) == 4 for r in got)
dt = math.dist([got[i][3] for i in range(3)], [expected[i][3] for i in range(3)])
E = mul(inv(got), expected)
angle = math.degrees(math.acos(max(-1.0, min(1.0, (E[0][0] + E[1][1] + E[2][2] - 1) / 2))))
moved = math.dist([expected[i][3] for i in range(3)], [0, 0, 0])
assert moved > 0.02, 'the scenes should differ by a few cm'
# Stage two's error on D405-noisy frames is ~1 mm / 0.2 deg (docs/stage2.md); 10x that.
assert dt < 0.01 and angle < 2.0, 'error %.4f m, %.2f deg (motion %.3f m)' % (dt, angle, moved)
assert out['inliers'] >= 10 and out['matches'] >= out['inliers'], out
q = out['X_C1C0']['quat_xyzw']
assert abs(sum(x * x for x in q) - 1) < 1e-9
PY
done

# 2. The box is gone from frame 1: the estimate fails, exit status 2, the JSON says why.
set +e
"$ODIL" pose --rgb0 "$WORK/a/wrist_rgb.png" --depth0 "$WORK/a/wrist_depth.png" \
  --mask0 "$WORK/a/wrist_mask.png" --rgb1 "$WORK/c/wrist_rgb.png" \
  --depth1 "$WORK/c/wrist_depth.png" --intrinsics "$K" > "$WORK/gone.json" 2> "$WORK/gone.err"
rc=$?
set -e
[ "$rc" -eq 2 ] || fail "expected exit status 2 when the object is gone, got $rc"
python3 -c "
import json; j = json.load(open('$WORK/gone.json')); assert not j['ok'] and j['status'] != 'kOk', j['status']
assert j['X_C1C0']['xyz'] == [0, 0, 0], 'a failed estimate must not report a pose'"
grep -q "estimate failed" "$WORK/gone.err" || fail "no failure message on stderr"

# 3. A real pair (hand-held RealSense, AprilTag ground truth), if the data is there.
DATA="$REPO/../shared/data/visp-rbt-apriltag"
if [ -d "$DATA" ]; then
  KR=$(python3 -c "
import json; c = json.load(open('$DATA/cam.json')); print('%r,%r,%r,%r' % (c['px'], c['py'], c['u0'], c['v0']))")
  "$ODIL" pose --rgb0 "$DATA/rgb/0080.png" --depth0 "$DATA/depth/0080.png" \
    --rgb1 "$DATA/rgb/0090.png" --depth1 "$DATA/depth/0090.png" --intrinsics "$KR" \
    --max-depth 2.0 > "$WORK/real.json"
  python3 - "$DATA/groundtruth.txt" "$WORK/real.json" <<'PY'
import json, math, sys
def q2m(q):
    x, y, z, w = q
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
poses = {}
for line in open(sys.argv[1]):
    if line.startswith('#'): continue
    v = line.split()
    poses[int(v[0])] = (q2m(list(map(float, v[4:8]))), list(map(float, v[1:4])))
(R0, t0), (R1, t1) = poses[80], poses[90]
# X_C1C0 = X_GC1^-1 X_GC0: R = R1^T R0, t = R1^T (t0 - t1).
R = [[sum(R1[k][i] * R0[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
t = [sum(R1[k][i] * (t0[k] - t1[k]) for k in range(3)) for i in range(3)]
out = json.load(open(sys.argv[2]))
assert out['ok'], out['status']
got = out['X_C1C0']['matrix']
dt = math.dist([got[i][3] for i in range(3)], t)
tr = sum(got[k][i] * R[k][i] for i in range(3) for k in range(3))  # trace(R_got^T R)
angle = math.degrees(math.acos(max(-1.0, min(1.0, (tr - 1) / 2))))
# Real depth reads ~2% far and the tag poses are noisy (data README): 2 cm / 2 deg, a few times
# what odil bench realdata measures on such pairs.
assert dt < 0.02 and angle < 2.0, 'real pair error %.4f m, %.2f deg' % (dt, angle)
PY
  echo "pose: real pair checked"
else
  echo "pose: $DATA absent, real-pair check skipped"
fi

# 4. Bad input: one-line errors naming the argument.
A="$WORK/a"
expect_fail "--rgb0" "$ODIL" pose --rgb0 "$WORK/none.png" --depth0 "$A/wrist_depth.png" \
  --rgb1 "$A/wrist_rgb.png" --depth1 "$A/wrist_depth.png" --intrinsics "$K"
expect_fail "--depth1" "$ODIL" pose --rgb0 "$A/wrist_rgb.png" --depth0 "$A/wrist_depth.png" \
  --rgb1 "$A/wrist_rgb.png" --depth1 "$WORK/none.png" --intrinsics "$K"
expect_fail "--rgb1" "$ODIL" pose --rgb0 "$A/wrist_rgb.png" --depth0 "$A/wrist_depth.png" \
  --rgb1 "$A/global_rgb.png" --depth1 "$A/global_depth.png" --intrinsics "$K"
expect_fail "--depth0" "$ODIL" pose --rgb0 "$A/wrist_rgb.png" --depth0 "$A/global_depth.png" \
  --rgb1 "$A/wrist_rgb.png" --depth1 "$A/wrist_depth.png" --intrinsics "$K"
expect_fail "16-bit" "$ODIL" pose --rgb0 "$A/wrist_rgb.png" --depth0 "$A/wrist_mask.png" \
  --rgb1 "$A/wrist_rgb.png" --depth1 "$A/wrist_depth.png" --intrinsics "$K"
expect_fail "--intrinsics" "$ODIL" pose --rgb0 "$A/wrist_rgb.png" --depth0 "$A/wrist_depth.png" \
  --rgb1 "$A/wrist_rgb.png" --depth1 "$A/wrist_depth.png" --intrinsics "432,432,423"
expect_fail "--intrinsics" "$ODIL" pose --rgb0 "$A/wrist_rgb.png" --depth0 "$A/wrist_depth.png" \
  --rgb1 "$A/wrist_rgb.png" --depth1 "$A/wrist_depth.png" --intrinsics "fx,432,423,239"
expect_fail "--intrinsics" "$ODIL" pose --rgb0 "$A/wrist_rgb.png" --depth0 "$A/wrist_depth.png" \
  --rgb1 "$A/wrist_rgb.png" --depth1 "$A/wrist_depth.png" --intrinsics "432,432,2000,239"
expect_fail "--mask0" "$ODIL" pose --rgb0 "$A/wrist_rgb.png" --depth0 "$A/wrist_depth.png" \
  --rgb1 "$A/wrist_rgb.png" --depth1 "$A/wrist_depth.png" --intrinsics "$K" \
  --mask0 "$A/global_mask.png"
expect_fail "--feature" "$ODIL" pose --rgb0 "$A/wrist_rgb.png" --depth0 "$A/wrist_depth.png" \
  --rgb1 "$A/wrist_rgb.png" --depth1 "$A/wrist_depth.png" --intrinsics "$K" --feature surf
echo "pose: all checks passed"
