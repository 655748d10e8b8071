# odil demo + odil run on lift_rack, end to end as a user runs them; then every bad input a
# demo folder can have is refused with one line naming it, and nothing is overwritten.
source "$(dirname "$0")/lib.bash"

"$ODIL" tasks | grep -q '^insert_pencil' || fail "odil tasks lists insert_pencil"

DEMO="$WORK/demo"
"$ODIL" demo --task lift_rack --out "$DEMO" --quiet > "$WORK/demo.log"
for f in demo.yaml trajectory.csv global_rgb.png global_depth.png global_mask.png wrist_rgb.png \
         wrist_depth.png wrist_mask.png; do
  [ -s "$DEMO/$f" ] || fail "demo is missing $f"
done
grep -q "act-act" "$DEMO/demo.yaml" || fail "demo.yaml names the act-act paradigm"

RUN="$WORK/run"
"$ODIL" run --demo "$DEMO" --out "$RUN" --seed 1 > "$WORK/run.log" 2> "$WORK/run.err" || true
[ -s "$RUN/result.json" ] || fail "run wrote no result.json: $(cat "$WORK/run.log" "$WORK/run.err")"
# Progress into a file: plain lines (no carriage return, no escape), events and status lines
# with the phase, robot time against its bound, elapsed and ETA.
if grep -q $'[\r\033]' "$WORK/run.err"; then fail "run progress in a log has terminal control codes"; fi
grep -q '^\[ *[0-9.]* s\] set up: 4dof' "$WORK/run.err" || fail "no set-up line: $(cat "$WORK/run.err")"
grep -Eq '^servo stage2 +t +[0-9.]+/60 s .*elapsed [0-9]+ s +ETA <= ' "$WORK/run.err" ||
  fail "no stage-2 status line with ETA: $(cat "$WORK/run.err")"
grep -Eq '^servo converged ' "$WORK/run.err" || fail "no converged status line"
grep -Eq '^replay t +[0-9.]+/[0-9.]+ s \( *[0-9]+%\) +elapsed .* ETA ' "$WORK/run.err" ||
  fail "no replay status line: $(cat "$WORK/run.err")"
status_lines=$(grep -c '^servo ' "$WORK/run.err")
[ "$status_lines" -le 30 ] || fail "a log gets a status line every 5 s and per stage, not $status_lines"
[ -s "$RUN/steps.csv" ] || fail "run wrote no steps.csv"
# The report's strips of key frames (issue 23): both cameras when each stage began and after
# the replay.
for k in "global, stage2 begins" "wrist, stage3 begins" "wrist, converged" "global, after the replay"; do
  grep -q "$k (t = " "$RUN/report.html" || fail "the report has no key frame '$k'"
done
python3 - "$RUN/result.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
assert r['format'] == 'odil.run' and r['complete'] is True, r
assert r["task"] == "lift_rack" and r["method"] == "odil" and r["seed"] == 1
assert [s['stage'] for s in r['servo']['stages']][:3] == ['stage1', 'stage2', 'stage3'], r['servo']['stages']
assert r['servo']['converged'], r['failure_reason']
assert r['servo']['final_error_mm'] < 3.0, r['servo']['final_error_mm']
assert r['success'], (r['failure_stage'], r['failure_reason'])
assert r['servo']['compute_time']['steps'] > 10
print('run ok: servo error %.2f mm / %.3f deg' % (r['servo']['final_error_mm'], r['servo']['final_error_deg']))
PY

# On a terminal (script(1) gives one): the status line is rewritten in place; --verbose adds a
# line per control period above it.
if command -v script > /dev/null; then
  script -qec "'$ODIL' run --demo '$DEMO' --out '$WORK/run_tty' --seed 1 --method fgr_icp --verbose --frames" \
    "$WORK/tty.log" > /dev/null || true
  grep -aq $'\r\033\\[2Kservo ' "$WORK/tty.log" || fail "no status line rewritten in place on a terminal"
  periods=$(grep -ao 's\] servo stage' "$WORK/tty.log" | wc -l)
  [ "$periods" -ge 5 ] || fail "--verbose printed $periods per-period lines"
  [ -s "$WORK/run_tty/result.json" ] || fail "the terminal run wrote no result.json"
  # --frames: the video's frames as PNG, one per servo step and every 0.5 s of the replay.
  frames=$(ls "$WORK/run_tty/frames" | grep -c '^[0-9]\{4\}\.png$')
  steps=$(( $(wc -l < "$WORK/run_tty/steps.csv") - 1 ))
  [ "$frames" -gt "$steps" ] || fail "--frames wrote $frames PNGs for $steps servo steps"
  [ "$(head -c 8 "$WORK/run_tty/frames/0000.png" | od -An -tx1 | tr -d ' ')" == 89504e470d0a1a0a ] ||
    fail "frames/0000.png is not a PNG"
  grep -q 'href="frames/"' "$WORK/run_tty/report.html" || fail "the report does not link the frames"
else
  echo "skip: script(1) not found, terminal progress not checked"
fi

# An existing run folder is not overwritten without --force, and is left untouched.
before=$(ls -l "$RUN" | md5sum)
expect_fail "not empty" "$ODIL" run --demo "$DEMO" --out "$RUN" --quiet
[ "$(ls -l "$RUN" | md5sum)" == "$before" ] || fail "run folder changed"
expect_fail "not empty" "$ODIL" demo --task lift_rack --out "$DEMO" --quiet

# --force never deletes the command's own input (issue 23): the demo as --out, or a folder that
# holds the demo and the user's other files.
demo_before=$(cd "$DEMO" && md5sum ./*)
expect_fail "holds this command's input" "$ODIL" run --demo "$DEMO" --out "$DEMO" --force --quiet
X="$WORK/x"
mkdir -p "$X"; cp -r "$DEMO" "$X/demo"; echo "mine" > "$X/notes.txt"
expect_fail "holds this command's input" "$ODIL" run --demo "$X/demo" --out "$X" --force --quiet
[ "$(cd "$DEMO" && md5sum ./*)" == "$demo_before" ] || fail "the demo changed"
[ -s "$X/notes.txt" ] && [ -s "$X/demo/demo.yaml" ] || fail "--force deleted an input's folder"

# One command per output folder (issue 23): a second run into the folder a first is writing is
# refused at once, naming the first; the first's result is whole.
"$ODIL" run --demo "$DEMO" --out "$WORK/shared" --seed 1 --quiet > "$WORK/first.log" 2>&1 &
first=$!
for _ in $(seq 50); do
  ls -a "$WORK" | grep -q '^\.shared\.lock$' && break
  sleep 0.1
done
expect_fail "another odil command (process $first) is writing this folder" \
  "$ODIL" run --demo "$DEMO" --out "$WORK/shared" --seed 2 --quiet
wait "$first" || true
python3 -c "import json,sys; r=json.load(open(sys.argv[1])); assert r['seed'] == 1, r['seed']" \
  "$WORK/shared/result.json" || fail "the first run's result is not seed 1's"
[ ! -e "$WORK/.shared.lock" ] || fail "the lock file was left behind"
# The same for odil demo, whose folder is locked before it demonstrates: the second demo is
# refused at once, not a minute later, and the first one's demo is whole (with its config.yaml).
"$ODIL" demo --task lift_rack --out "$WORK/demo2" --quiet > "$WORK/demo2.log" 2>&1 &
first=$!
for _ in $(seq 50); do
  ls -a "$WORK" | grep -q '^\.demo2\.lock$' && break
  sleep 0.1
done
started=$(date +%s)
expect_fail "another odil command (process $first) is writing this folder" \
  "$ODIL" demo --task lift_rack --out "$WORK/demo2" --force --quiet
[ $(( $(date +%s) - started )) -le 10 ] || fail "the second demo was not refused at once"
wait "$first" || fail "the first demo failed: $(cat "$WORK/demo2.log")"
[ -s "$WORK/demo2/demo.yaml" ] && [ -s "$WORK/demo2/config.yaml" ] ||
  fail "the first demo is not whole: $(ls "$WORK/demo2")"
[ ! -e "$WORK/.demo2.lock" ] || fail "the demo's lock file was left behind"

# Bad demo folders.
expect_fail "does not exist" "$ODIL" run --demo "$WORK/nothing" --out "$WORK/r1" --quiet
BAD="$WORK/bad"
cp -r "$DEMO" "$BAD"; rm "$BAD/wrist_depth.png"
expect_fail "wrist_depth.png" "$ODIL" run --demo "$BAD" --out "$WORK/r2" --quiet
rm -rf "$BAD"; cp -r "$DEMO" "$BAD"; sed -i 's/^format_version: 1/format_version: 7/' "$BAD/demo.yaml"
expect_fail "format version" "$ODIL" run --demo "$BAD" --out "$WORK/r3" --quiet
rm -rf "$BAD"; cp -r "$DEMO" "$BAD"; cp "$DEMO/global_mask.png" "$BAD/wrist_mask.png"
expect_fail "wrist_mask.png" "$ODIL" run --demo "$BAD" --out "$WORK/r4" --quiet
rm -rf "$BAD"; cp -r "$DEMO" "$BAD"; head -c 100 "$DEMO/trajectory.csv" > "$BAD/trajectory.csv"
expect_fail "trajectory.csv" "$ODIL" run --demo "$BAD" --out "$WORK/r5" --quiet
for r in r1 r2 r3 r4 r5; do [ ! -e "$WORK/$r" ] || fail "a refused run left $r behind"; done

# Bad arguments.
expect_fail "unknown task" "$ODIL" demo --task no_such_task --out "$WORK/d2" --quiet
expect_fail "condition" "$ODIL" run --demo "$DEMO" --out "$WORK/r6" --condition 5dof --quiet
expect_fail "method" "$ODIL" run --demo "$DEMO" --out "$WORK/r7" --method magic --quiet
# Numbers out of range are refused, never wrapped or replaced by a default (issue 23).
expect_fail "a seed is an integer >= 0 (0 to 18446744073709551615), got '-1'" \
  "$ODIL" run --demo "$DEMO" --out "$WORK/r8" --seed -1 --quiet
expect_fail "a seed is at most 18446744073709551615" \
  "$ODIL" demo --task lift_rack --out "$WORK/d4" --seed 99999999999999999999 --quiet
expect_fail "got '-1'" "$ODIL" task check --task lift_rack --first-seed -1
expect_fail "got '-1'" "$ODIL" bench tasks --quick --first-seed -1 --out "$WORK/b1"
expect_fail "--trials: Value 0 not in range 1 to 100000" "$ODIL" bench tasks --quick --trials 0 --out "$WORK/b2"
expect_fail "--jobs: Value 0 not in range 1 to 256" "$ODIL" bench tasks --quick --jobs 0 --out "$WORK/b3"
expect_fail "--jobs: Value 100000 not in range 1 to 256" "$ODIL" bench ablate --quick --jobs 100000 --out "$WORK/b4"
for f in r8 d4 b1 b2 b3 b4; do [ ! -e "$WORK/$f" ] || fail "a refused command made $f"; done
# --task-file is a path, whatever its name looks like: a folder is named as one.
mkdir "$WORK/adir"
(cd "$WORK" && expect_fail "task file 'adir' is a folder, not a file" "$ODIL" task check --task-file adir)
echo ok
