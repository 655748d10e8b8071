# odil run --record, then odil playback: the controller run again offline on the recorded frames
# and joint states commands what it commanded live (to rounding); a recording whose frames were
# tampered with is caught at the period the controller first acts differently; bad recordings
# and arguments get one-line errors and nothing is overwritten.
source "$(dirname "$0")/lib.bash"

DEMO="$WORK/demo"
"$ODIL" demo --task lift_rack --out "$DEMO" --quiet > "$WORK/demo.log"
RUN="$WORK/run"
"$ODIL" run --demo "$DEMO" --out "$RUN" --seed 1 --record --quiet > "$WORK/run.log" || true
REC="$RUN/recording"
[ -s "$REC/recording.json" ] || fail "run --record wrote no recording.json: $(cat "$WORK/run.log")"
[ -s "$REC/config.yaml" ] || fail "the recording has no config.yaml"
python3 - "$REC/recording.json" "$RUN/result.json" <<'PY'
import json, os, sys
rec = json.load(open(sys.argv[1]))
run = json.load(open(sys.argv[2]))
assert rec['format'] == 'odil.recording' and rec['version'] == 1
assert [c['mount'] for c in rec['cameras']] == ['eye_to_hand', 'eye_in_hand'], rec['cameras']
assert rec['source']['task'] == 'lift_rack' and rec['source']['seed'] == 1
assert rec['outcome']['converged'] == run['servo']['converged']
steps = run['servo']['compute_time']['steps']
assert len(rec['periods']) == steps, (len(rec['periods']), steps)
frames = [f for p in rec['periods'] for f in p['frames']]
assert len(frames) > steps / 2, len(frames)
for f in frames:
    for k in ('rgb', 'depth'):
        assert os.path.getsize(os.path.join(os.path.dirname(sys.argv[1]), f[k])) > 0
print('recorded %d periods, %d frames' % (len(rec['periods']), len(frames)))
PY

# Played back: every joint target as live, to rounding: the calibrated extrinsics' quaternion is
# renormalised when read back (geometry::Pose), which moves its last bit (docs/playback.md).
OUT="$WORK/playback"
"$ODIL" playback --recording "$REC" --out "$OUT" --tolerance-rad 1e-12 --quiet > "$WORK/pb.log" ||
  fail "playback did not reproduce the run: $(cat "$WORK/pb.log")"
grep -q "REPRODUCED" "$WORK/pb.log" || fail "no REPRODUCED line: $(cat "$WORK/pb.log")"
python3 - "$OUT/playback.json" <<'PY'
import json, sys
p = json.load(open(sys.argv[1]))
assert p['format'] == 'odil.playback' and p['reproduced'] is True, p
assert p['max_joint_deviation_rad'] <= 1e-12, p['max_joint_deviation_rad']
assert p['periods_played'] == p['periods_recorded'] > 10
assert p['frames_missing'] == 0 and p['frames_unused'] == 0, p
assert p['playback']['converged'] == p['live']['converged']
if 'X_RBt_difference_m' in p:
    assert p['X_RBt_difference_m'] <= 1e-12 and p['X_RBt_difference_rad'] <= 1e-6, p
print('playback ok: %d periods, %d commands' % (p['periods_played'], p['joint_commands_compared']))
PY

# Tampered: a wrist frame of the middle of the run replaced by the one before it. The
# controller must act differently from that period on (and not before it).
BAD="$WORK/bad"
cp -r "$REC" "$BAD"
k=$(python3 - "$BAD" <<'PY'
import json, os, shutil, sys
d = sys.argv[1]
rec = json.load(open(os.path.join(d, 'recording.json')))
wrist = [(k, f) for k, p in enumerate(rec['periods']) for f in p['frames'] if f['camera'] == 1]
k, f = wrist[len(wrist) // 2]
_, g = wrist[len(wrist) // 2 - 8]
for key in ('rgb', 'depth'):
    shutil.copy(os.path.join(d, g[key]), os.path.join(d, f[key]))
print(k)
PY
)
if "$ODIL" playback --recording "$BAD" --quiet > "$WORK/bad.log" 2> "$WORK/bad.err"; then
  fail "a tampered recording was reproduced"
fi
grep -q "diverged from the recording at period" "$WORK/bad.err" || fail "$(cat "$WORK/bad.err")"
period=$(sed -n 's/.*at period \([0-9]*\).*/\1/p' "$WORK/bad.err")
[ "$period" -ge "$k" ] || fail "divergence reported at period $period, before the tampered $k"
echo "tampered frame at period $k caught at period $period"

# Bad recordings and arguments.
expect_fail "not a recording folder" "$ODIL" playback --recording "$WORK/nothing" --quiet
rm -rf "$BAD"; cp -r "$REC" "$BAD"; rm "$BAD/recording.json"
expect_fail "interrupted or never finished" "$ODIL" playback --recording "$BAD" --quiet
rm -rf "$BAD"; cp -r "$REC" "$BAD"; head -c 300 "$REC/recording.json" > "$BAD/recording.json"
expect_fail "not valid JSON" "$ODIL" playback --recording "$BAD" --quiet
rm -rf "$BAD"; cp -r "$REC" "$BAD"
rm "$BAD/$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['periods'][3]['frames'][0]['rgb'])" "$REC/recording.json")"
expect_fail "does not exist" "$ODIL" playback --recording "$BAD" --quiet
rm -rf "$BAD"; cp -r "$REC" "$BAD"
python3 - "$BAD/recording.json" <<'PY'
import json, sys
rec = json.load(open(sys.argv[1]))
rec['outcome']['X_RBt'] = {'xyz': [0, 0], 'quat_xyzw': [0, 0, 0, 1]}
json.dump(rec, open(sys.argv[1], 'w'))
PY
expect_fail "outcome.X_RBt.xyz: expected 3 finite numbers" "$ODIL" playback --recording "$BAD" --quiet
# source.task is only printed (no --quiet): another type than a string is shown as "?", where it
# used to end the playback with nlohmann's "type_error.302: type must be string, but is number".
rm -rf "$BAD"; cp -r "$REC" "$BAD"
python3 - "$BAD/recording.json" <<'PY'
import json, sys
rec = json.load(open(sys.argv[1]))
rec['source']['task'] = 5
json.dump(rec, open(sys.argv[1], 'w'))
PY
"$ODIL" playback --recording "$BAD" > "$WORK/task.log" 2>&1 ||
  fail "a recording whose source.task is a number did not play back: $(cat "$WORK/task.log")"
grep -q "periods of .* (?, " "$WORK/task.log" || fail "no '?' task in: $(cat "$WORK/task.log")"
expect_fail "does not exist" "$ODIL" playback --recording "$REC" --demo "$WORK/nodemo" --quiet
before=$(ls -l "$OUT" | md5sum)
expect_fail "not empty" "$ODIL" playback --recording "$REC" --out "$OUT" --quiet
[ "$(ls -l "$OUT" | md5sum)" == "$before" ] || fail "playback --out folder changed"
expect_fail "tolerance" "$ODIL" playback --recording "$REC" --tolerance-rad -1 --quiet
echo ok
