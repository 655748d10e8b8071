# A user's own task, written as data only (docs/examples/lift_tray: a task file and an object
# file outside assets/): odil demo --task-file records it, odil run --task-file runs a trial of
# it end to end, and a broken copy of the file is refused naming the field.
source "$(dirname "$0")/lib.bash"
EXAMPLE="$(cd "$(dirname "$0")/../../docs/examples/lift_tray" && pwd)"

"$ODIL" demo --task-file "$EXAMPLE/lift_tray.yaml" --out "$WORK/demo" --quiet > "$WORK/demo.log"
grep -q "^task: lift_tray" "$WORK/demo/demo.yaml" || fail "the demo names the user's task"
"$ODIL" run --demo "$WORK/demo" --task-file "$EXAMPLE/lift_tray.yaml" --out "$WORK/run" --seed 2 \
  --quiet > "$WORK/run.log" || true
python3 - "$WORK/run/result.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
assert r['task'] == 'lift_tray' and r['complete'], r
assert r['success'], (r['failure_stage'], r['failure_reason'])
labels = [m['label'] for m in r['evaluation']['measurements']]
assert any('upright' in l for l in labels) and any('above' in l for l in labels), labels
print('user task ok: servo %.2f mm' % r['servo']['final_error_mm'])
PY

# A typo in the user's file is one line naming the file, the field and the line.
sed -e 's/max_tilt_deg: 5/max_tilt_dg: 5/' -e "s|file: objects/tray.yaml|file: $EXAMPLE/objects/tray.yaml|" \
  "$EXAMPLE/lift_tray.yaml" > "$WORK/broken.yaml"
expect_fail "max_tilt_dg" "$ODIL" demo --task-file "$WORK/broken.yaml" --out "$WORK/d2" --quiet
[ ! -e "$WORK/d2" ] || fail "a refused demo left a folder behind"

# A demo that does not achieve its own task is refused, with the predicate's verdict (issue 23):
# the same task asking for the tray 50 cm up, which the scripted 8 cm lift never reaches.
sed -e 's/height: 0.07}}/height: 0.5}}/' -e "s|file: objects/tray.yaml|file: $EXAMPLE/objects/tray.yaml|" \
  "$EXAMPLE/lift_tray.yaml" > "$WORK/too_high.yaml"
grep -q "height: 0.5}}" "$WORK/too_high.yaml" || fail "the test's edit of the task file did not apply"
expect_fail "did not achieve the task" "$ODIL" demo --task-file "$WORK/too_high.yaml" --out "$WORK/d3" --quiet
[ ! -e "$WORK/d3" ] || fail "a failed demo was written"
"$ODIL" demo --task-file "$WORK/too_high.yaml" --out "$WORK/d3" --keep-failed --quiet > "$WORK/d3.log"
grep -q "NOT achieved" "$WORK/d3.log" || fail "--keep-failed did not say the predicate failed"
[ -s "$WORK/d3/demo.yaml" ] || fail "--keep-failed wrote no demo"
grep -q "task predicate on the demo: achieved" "$WORK/demo.log" || fail "the good demo's verdict is missing"

# The fourth paradigm (issue 23): docs/examples/tidy_blocks, Rearrange-Rearrange. Both arms pick
# (key poses in the objects' frame, moved by dX_RO) and place in R, one after the other; then the
# left arm's act (it takes the cube again) is replayed in joint space.
TIDY="$(cd "$(dirname "$0")/../../docs/examples/tidy_blocks" && pwd)/tidy_blocks.yaml"
"$ODIL" demo --task-file "$TIDY" --out "$WORK/tidy_demo" --quiet > "$WORK/tidy_demo.log"
grep -q "paradigm: rearrange-rearrange" "$WORK/tidy_demo/demo.yaml" || fail "the demo is not rearrange-rearrange"
grep -Eq "^  left  rearrange .*key poses" "$WORK/tidy_demo.log" && grep -Eq "^  right rearrange .*key poses" "$WORK/tidy_demo.log" ||
  fail "both arms should rearrange: $(cat "$WORK/tidy_demo.log")"
"$ODIL" run --demo "$WORK/tidy_demo" --task-file "$TIDY" --out "$WORK/tidy_run" --seed 2 --quiet > /dev/null || true
python3 - "$WORK/tidy_run/result.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
assert r['task'] == 'tidy_blocks' and r['complete'], r
assert r['success'], (r['failure_stage'], r['failure_reason'])
phases = r['adaptation']['phases']
picks = [p for p in phases if 'object frame, moved by dX_RO' in p['description']]
places = [p for p in phases if p['primitive'] == 'rearrange' and 'robot frame' in p['description']]
assert {p['arm'] for p in picks} == {'left', 'right'}, picks
assert {p['arm'] for p in places} == {'left', 'right'}, [p['description'] for p in phases]
# Serialised: one arm's rearrange ends before the other's begins.
ends = {arm: max(p['t_end_s'] for p in phases if p['arm'] == arm and p['primitive'] == 'rearrange') for arm in ('left', 'right')}
begins = {arm: min(p['t_begin_s'] for p in phases if p['arm'] == arm and p['primitive'] == 'rearrange') for arm in ('left', 'right')}
first, second = sorted(('left', 'right'), key=lambda a: begins[a])
assert ends[first] <= begins[second] + 1e-9, (begins, ends)
# Then the left arm's act, replayed in joint space, after both rearranges.
replays = [p for p in phases if p['primitive'] == 'act' and p['description'].startswith('joint-space replay')]
assert [p['arm'] for p in replays] == ['left'], [p['description'] for p in phases]
assert replays[0]['t_begin_s'] >= max(ends.values()) - 1e-9, (replays[0], ends)
print('rearrange-rearrange ok: servo %.2f mm, %s then %s, then the left act replayed in joint space' % (r['servo']['final_error_mm'], first, second))
PY

# odil task check (issue 23): the user's task passes; the one asking for 50 cm fails at the
# demonstrator's verdict, with exit code 1.
"$ODIL" task check --task-file "$EXAMPLE/lift_tray.yaml" --conditions 4dof --placements 1 \
  --demo-seeds 1 > "$WORK/check.log" || fail "task check of the example failed: $(cat "$WORK/check.log")"
for line in "^parse    ok: act-act, servo arm right" "^compile  ok: [0-9]+ geoms, [0-9]+ bodies; resting contacts [0-9]+ of the [0-9]+" \
            "^demo     ok \(world seed 0\): achieved" "^  4dof +1 .*\| ok +\| ok +\| ok$" "^summary: 1 of 1 placements pass$"; do
  grep -Eq "$line" "$WORK/check.log" || fail "task check printed no '$line': $(cat "$WORK/check.log")"
done
if "$ODIL" task check --task-file "$WORK/too_high.yaml" --conditions 4dof --placements 1 --demo-seeds 1 \
  > "$WORK/check_bad.log" 2>&1; then
  fail "task check passed a task whose demo does not achieve it"
fi
grep -q "^demo     FAILED (world seed 0): the demonstration of lift_tray did not achieve the task: above(tray)" "$WORK/check_bad.log" ||
  fail "task check did not give the predicate's verdict: $(cat "$WORK/check_bad.log")"
# A fixed post where placement 4dof seed 1 puts the test bottleneck (tray 4 deg and (+2.0, +4.7)
# cm from the demo's, so X_RBt = (0.471, -0.113, 0.200) in R), clear of the demo's own
# bottleneck 5.6 cm away: the servo arm standing there is in collision, named with the object.
mkdir -p "$WORK/post_objects"
printf 'name: post\nmjcf: post.xml\nfree: false\n' > "$WORK/post_objects/post.yaml"
echo '<geom name="${name}/block" type="box" size="0.012 0.012 0.05" pos="0 0 0.04" contype="2" conaffinity="3"/>' \
  > "$WORK/post_objects/post.xml"
sed -e "s|file: objects/tray.yaml|file: $EXAMPLE/objects/tray.yaml|" \
  -e "s|^task_object: tray|    - {name: post, file: $WORK/post_objects/post.yaml, pose: {xyz: [0.471, -0.113, 0.20]}}\n&|" \
  "$EXAMPLE/lift_tray.yaml" > "$WORK/post.yaml"
grep -q "name: post" "$WORK/post.yaml" || fail "the test's edit of the task file did not apply"
"$ODIL" task check --task-file "$WORK/post.yaml" --conditions 4dof --placements 1 --demo-seeds 1 \
  > "$WORK/check_post.log" 2>&1 || fail "task check failed on the post task: $(cat "$WORK/check_post.log")"
grep -Eq "^  4dof +1 .*\| in collision: right/[a-z_0-9]+ touches post, [0-9.]+ mm deep" "$WORK/check_post.log" ||
  fail "task check did not report the servo arm in collision at the bottleneck: $(cat "$WORK/check_post.log")"
grep -q "^summary: 0 of 1 placements pass; not: 4dof seed 1$" "$WORK/check_post.log" ||
  fail "task check's summary did not count the collision: $(cat "$WORK/check_post.log")"
echo ok
