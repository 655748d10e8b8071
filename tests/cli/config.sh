# The YAML configuration (docs/config.md) as a user meets it: `odil config show` prints every
# default, a bad key or value is one line naming it (before anything runs), `odil run` writes the
# config it used beside result.json, and re-running with that file repeats the trial exactly.
source "$(dirname "$0")/lib.bash"

# --- config show ---------------------------------------------------------------------------------
"$ODIL" config show > "$WORK/defaults.yaml"
for section in trial world servo adapt; do
  grep -q "^$section:" "$WORK/defaults.yaml" || fail "config show has no $section section"
done
grep -q "^    gain_per_s: 1  # 1/s, > 0$" "$WORK/defaults.yaml" || fail "servo.law.gain_per_s with unit and range"
grep -q "^  seed: 1  # >= 0$" "$WORK/defaults.yaml" || fail "trial.seed defaults to 1"
# Its output is a config file: read back, it prints the same (every key, exact values).
"$ODIL" config show --config "$WORK/defaults.yaml" > "$WORK/again.yaml"
cmp -s "$WORK/defaults.yaml" "$WORK/again.yaml" || fail "config show round trip: $(diff "$WORK/defaults.yaml" "$WORK/again.yaml" | head -5)"
# A partial file: given keys change, the rest keep their defaults.
printf 'servo:\n  timeout_s: 45\n' > "$WORK/partial.yaml"
"$ODIL" config show --config "$WORK/partial.yaml" > "$WORK/partial_full.yaml"
[ "$(diff "$WORK/defaults.yaml" "$WORK/partial_full.yaml" | grep -c '^[<>]')" == 2 ] || fail "one key changed"
grep -q "^  timeout_s: 45  # s, > 0$" "$WORK/partial_full.yaml" || fail "servo.timeout_s: 45 applied"

# --- bad files: one line naming the file and the dotted key --------------------------------------
printf 'servo:\n  law:\n    lambda: 1\n' > "$WORK/unknown.yaml"
expect_fail "$WORK/unknown.yaml: servo.law.lambda (line 3): unknown key 'lambda'" \
  "$ODIL" config show --config "$WORK/unknown.yaml"
printf 'servo:\n  law:\n    gain_per_s: -1\n' > "$WORK/range.yaml"
expect_fail "servo.law.gain_per_s (line 3): -1 is out of range: expected > 0 (1/s)" \
  "$ODIL" config show --config "$WORK/range.yaml"
printf 'world:\n  sensor_noise: maybe\n' > "$WORK/type.yaml"
expect_fail "world.sensor_noise" "$ODIL" config show --config "$WORK/type.yaml"
printf 'servo:\n  wrist:\n    matcher:\n      type: superglue\n' > "$WORK/choice.yaml"
expect_fail "'superglue' is not one of: mnn_ratio, xfeat_mnn, lighterglue" \
  "$ODIL" config show --config "$WORK/choice.yaml"
expect_fail "$WORK/missing.yaml: cannot open" "$ODIL" config show --config "$WORK/missing.yaml"

# --- camera models (world.cameras): every field in the dump with its unit, bad ones named --------
grep -q "^  cameras:$" "$WORK/defaults.yaml" || fail "config show has no world.cameras"
for model in d415 d405; do
  grep -q "^    $model:$" "$WORK/defaults.yaml" || fail "config show has no world.cameras.$model"
done
grep -q "^      width: 848  # px, \[16, 8192\]$" "$WORK/defaults.yaml" || fail "world.cameras.d405.width"
grep -q "^      fovy_deg: 42.5  # deg, vertical field of view, (1, 179)$" "$WORK/defaults.yaml" \
  || fail "world.cameras.d415.fovy_deg"
grep -q "^        subpixel_sigma_px: 0.08  # px" "$WORK/defaults.yaml" || fail "depth_noise.subpixel_sigma_px"
grep -q "^        shot_gain: 0.07  # 8-bit" "$WORK/defaults.yaml" || fail "rgb_noise.shot_gain"
printf 'world:\n  cameras:\n    d405:\n      width: -1\n' > "$WORK/camera_range.yaml"
expect_fail "$WORK/camera_range.yaml: world.cameras.d405.width (line 4): -1 is out of range: expected [16, 8192] (px)" \
  "$ODIL" config show --config "$WORK/camera_range.yaml"
printf 'world:\n  cameras:\n    d405:\n      depth_noise:\n        sigma: 1\n' > "$WORK/camera_key.yaml"
expect_fail "world.cameras.d405.depth_noise.sigma (line 5): unknown key 'sigma'" \
  "$ODIL" config show --config "$WORK/camera_key.yaml"

# --- demo and run write the config they used ---------------------------------------------------
DEMO="$WORK/demo"
"$ODIL" demo --task lift_rack --out "$DEMO" --quiet > "$WORK/demo.log"
cmp -s "$DEMO/config.yaml" "$WORK/defaults.yaml" || fail "demo wrote its config.yaml"
# A bad config is refused before the trial runs and leaves no run folder behind.
expect_fail "servo.law.lambda" "$ODIL" run --demo "$DEMO" --out "$WORK/bad_run" --config "$WORK/unknown.yaml" --quiet
[ ! -e "$WORK/bad_run" ] || fail "a refused run left a folder"
# A camera that does not take the demo's images (another size here) is refused, naming both.
printf 'world:\n  cameras:\n    d405:\n      width: 424\n      height: 240\n' > "$WORK/small_wrist.yaml"
expect_fail "the wrist camera 'wrist' (world.cameras.d405) takes 424x240" \
  "$ODIL" run --demo "$DEMO" --out "$WORK/small_run" --config "$WORK/small_wrist.yaml" --quiet
[ ! -e "$WORK/small_run" ] || fail "a refused camera left a run folder"

# DINOBot keeps the runs short (~12 s each) and, using no global registration, is bit-exact
# between runs: odil and fgr_icp go through Open3D's FGR/RANSAC on OpenMP threads, and their
# re-runs differ in the last bits (docs/config.md).
R1="$WORK/run1"
"$ODIL" run --demo "$DEMO" --out "$R1" --method dinobot --seed 2 --quiet > "$WORK/run1.log" \
  || fail "run 1: $(tail -3 "$WORK/run1.log")"
[ -s "$R1/config.yaml" ] || fail "run wrote no config.yaml"
grep -q "^  method: dinobot" "$R1/config.yaml" || fail "config.yaml records the method"
grep -q "^  seed: 2 " "$R1/config.yaml" || fail "config.yaml records the seed"

# Re-run from RUN/config.yaml alone (no --method, no --seed): the same trial, the same numbers.
R2="$WORK/run2"
"$ODIL" run --demo "$DEMO" --out "$R2" --config "$R1/config.yaml" --quiet > "$WORK/run2.log" \
  || fail "run 2: $(tail -3 "$WORK/run2.log")"
cmp -s "$R1/config.yaml" "$R2/config.yaml" || fail "the re-run's config differs"

# A changed config takes effect, and an explicit flag overrides the file's trial section.
sed -e 's/^  sensor_noise: true/  sensor_noise: false/' -e 's/^  seed: 2 /  seed: 7 /' \
  "$R1/config.yaml" > "$WORK/noiseless.yaml"
R3="$WORK/run3"
"$ODIL" run --demo "$DEMO" --out "$R3" --config "$WORK/noiseless.yaml" --seed 2 --quiet > "$WORK/run3.log" \
  || fail "run 3: $(tail -3 "$WORK/run3.log")"
grep -q "^  seed: 2 " "$R3/config.yaml" || fail "--seed overrides the config's trial.seed"
grep -q "^  sensor_noise: false" "$R3/config.yaml" || fail "run 3 used the noiseless config"

python3 - "$R1/result.json" "$R2/result.json" "$R3/result.json" <<'PY'
import json, sys
r1, r2, r3 = (json.load(open(p)) for p in sys.argv[1:])
def numbers(r):
    # Everything the trial measured in the world; wall and compute times are the machine's.
    s = dict(r['servo'])
    s.pop('compute_time')
    return {k: r[k] for k in ('method', 'condition', 'seed', 'success', 'failure_stage',
                              'failure_reason', 'placement', 'adaptation', 'execution_s',
                              'evaluation')} | {'servo': s}
assert r1['method'] == 'dinobot' and r1['seed'] == 2, (r1['method'], r1['seed'])
assert r1['servo']['stages'], r1['servo']
n1, n2, n3 = numbers(r1), numbers(r2), numbers(r3)
assert n1 == n2, '\n'.join('%s: %s vs %s' % (k, n1[k], n2[k]) for k in n1 if n1[k] != n2[k])
assert n3['placement'] == n1['placement'], 'same seed, same placement'
assert n3['servo'] != n1['servo'], 'sensor_noise: false changed nothing'
print('re-run identical: servo error %.4f mm / %.4f deg, %s' % (
    r1['servo']['final_error_mm'], r1['servo']['final_error_deg'],
    'success' if r1['success'] else 'failure (%s)' % r1['failure_stage']))
PY

# --- the other commands take --config too, and write the one they used --------------------------
printf 'world:\n  sensor_noise: false\n' > "$WORK/quiet_world.yaml"
"$ODIL" sim render --out "$WORK/render" --config "$WORK/quiet_world.yaml" > /dev/null
grep -q "^  sensor_noise: false" "$WORK/render/config.yaml" || fail "sim render used the config's world"
"$ODIL" sim render --out "$WORK/render2" > /dev/null
python3 - "$WORK/render/global_depth.png" "$WORK/render2/global_depth.png" <<'PY' || fail "noise-free render equals the noisy one"
import sys
a, b = (open(p, 'rb').read() for p in sys.argv[1:])
sys.exit(0 if a != b else 1)
PY
expect_fail "servo.law.lambda" "$ODIL" sim render --out "$WORK/render3" --config "$WORK/unknown.yaml"
[ ! -e "$WORK/render3" ] || fail "a refused render left a folder"
printf 'adapt:\n  ik:\n    max_restarts: 3\n' > "$WORK/ik.yaml"
"$ODIL" bench kinematics --targets 20 --config "$WORK/ik.yaml" --out "$WORK/bk" > "$WORK/bk.log"
grep -q "^    max_restarts: 3 " "$WORK/bk/config.yaml" || fail "bench kinematics wrote its config"
grep -q '"max_restarts": 3' "$WORK/bk/results.json" || fail "bench kinematics used adapt.ik"
grep -q -- "--config $WORK/ik.yaml" "$WORK/bk/results.md" || fail "results.md names the config"
for cmd in "bench matchers --quick" "bench kinematics --quick" "bench realdata --data $WORK" \
           "pose --rgb0 a.png --depth0 a.png --rgb1 b.png --depth1 b.png --intrinsics 1,1,1,1"; do
  # shellcheck disable=SC2086
  expect_fail "servo.law.lambda" "$ODIL" $cmd --config "$WORK/unknown.yaml"
done
echo ok
