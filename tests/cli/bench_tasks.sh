# odil bench tasks --quick end to end on one task, then what makes a long evaluation practical:
# resume (a second run does nothing), shards + merge give the same table as one run, Ctrl-C-free
# bad inputs (a folder that is not a benchmark, a different benchmark, a bad shard) are refused.
source "$(dirname "$0")/lib.bash"

OUT="$WORK/bench"
# The quick variant, restricted to one task so that CI stays fast (4 trials, both cores).
"$ODIL" bench tasks --quick --trials 1 --tasks lift_rack --out "$OUT" > "$WORK/bench.log" 2> "$WORK/bench.err" \
  || fail "bench tasks failed: $(tail -5 "$WORK/bench.err")"
grep -q "Task success (paper Table II, simulated)" "$WORK/bench.log" || fail "no Table II printed"
grep -q "^odil bench tasks --quick" "$WORK/bench.log" || fail "the command line is printed first"
grep -q "trials/hour" "$WORK/bench.log" || fail "throughput is printed"
grep -q "ETA" "$WORK/bench.err" || fail "progress shows an ETA"
for f in results.md results.json report.html bench.json config.yaml demos/lift_rack/demo.yaml; do
  [ -s "$OUT/$f" ] || fail "bench tasks wrote no $f"
done
# Without --config the benchmark's config is the defaults (docs/config.md).
"$ODIL" config show > "$WORK/defaults.yaml"
cmp -s "$OUT/config.yaml" "$WORK/defaults.yaml" || fail "OUT/config.yaml is not the defaults"
python3 - "$OUT/results.json" <<'PY'
import json, os, sys
r = json.load(open(sys.argv[1]))
assert r['format'] == 'odil.bench', r['format']
trials = r['trials']
assert sorted(t['method'] for t in trials) == ['dinobot', 'fgr_icp', 'odil', 'robotap'], trials
for t in trials:
    assert t['task'] == 'lift_rack' and t['condition'] == '4dof' and t['seed'] == 1, t
    assert t['failure_stage'] != 'crash', t
    assert (t['failure_reason'] == '') == t['success'], t
    folder = os.path.join(os.path.dirname(sys.argv[1]), t['folder'])
    assert os.path.isfile(os.path.join(folder, 'report.html')), folder
    # The trial's own config, re-runnable with `odil run --config`: its method and seed.
    config = open(os.path.join(folder, 'config.yaml')).read()
    assert '\n  method: %s  #' % t['method'] in config and '\n  seed: 1  #' in config, folder
odil = [t for t in trials if t['method'] == 'odil'][0]
assert odil['success'], odil
table = r['tables'][0]
assert table['title'].startswith('Task success'), table['title']
assert table['rows'][0]['4dof ODIL'] == 100, table['rows'][0]
# The control loop (issue 22): one row per method, counts that add up with the trials' own.
loop = [t for t in r['tables'] if t['title'].startswith('Control loop')]
assert len(loop) == 1, [t['title'] for t in r['tables']]
rows = {row['method']: row for row in loop[0]['rows']}
assert len(rows) == 4, rows  # One per method.
odil_ct = odil['compute_time']
for key in ('median_ms', 'p99_ms', 'max_ms', 'per_stage', 'wrist', 'global'):
    assert key in odil_ct, (key, odil_ct)
assert odil_ct['median_ms'] <= odil_ct['p99_ms'] <= odil_ct['max_ms'], odil_ct
assert sum(s['steps'] for s in odil_ct['per_stage'].values()) == odil_ct['steps'], odil_ct
odil_row = [row for name, row in rows.items() if name.startswith('ODIL')][0]
assert odil_row['steps'] == odil_ct['steps'], (odil_row, odil_ct)
assert odil_row['steps over 100 ms'] == odil_ct['steps_over_budget'], (odil_row, odil_ct)
assert odil_ct['wrist']['frames'] > 0 and odil_row['wrist rate'] > 0, (odil_row, odil_ct)
print('bench ok: ' + ', '.join('%s %s' % (t['method'], 'ok' if t['success'] else t['failure_stage']) for t in trials))
PY
grep -q "^## Control loop" "$OUT/results.md" || fail "results.md has no control-loop table"

# Resume: the same command finds every trial done and runs none.
"$ODIL" bench tasks --quick --trials 1 --tasks lift_rack --out "$OUT" > /dev/null 2> "$WORK/resume.err"
grep -q "4 already done, 0 to run" "$WORK/resume.err" || fail "resume: $(cat "$WORK/resume.err")"

# A trial whose process crashed (the form RecordCrash writes: no servo section) is counted, and
# the report is still written (it once threw on the missing servo error and lost the tables).
CRASHED="$OUT/trials/lift_rack/4dof/robotap/seed_1"
cp -r "$CRASHED" "$WORK/crashed.bak"
printf '%s\n' '{"format": "odil.run", "version": 1, "complete": true, "interrupted": false,
  "task": "lift_rack", "method": "robotap", "condition": "4dof", "seed": 1, "success": false,
  "failure_stage": "crash", "failure_reason": "trial process killed by signal 11"}' > "$CRASHED/result.json"
"$ODIL" bench tasks --quick --trials 1 --tasks lift_rack --out "$OUT" > "$WORK/crash.log" 2> "$WORK/crash.err" \
  || fail "the report of a benchmark with a crashed trial: $(tail -3 "$WORK/crash.err")"
grep -q "Task success (paper Table II, simulated)" "$WORK/crash.log" || fail "no table with a crashed trial"
python3 - "$OUT/results.json" <<'PY'
import json, sys
trials = json.load(open(sys.argv[1]))['trials']
crashed = [t for t in trials if t['failure_stage'] == 'crash']
assert len(crashed) == 1 and crashed[0]['method'] == 'robotap' and 'signal 11' in crashed[0]['failure_reason'], crashed
PY
rm -r "$CRASHED" && cp -r "$WORK/crashed.bak" "$CRASHED"

# A complete result.json with a field of the wrong type: the resume refuses it, naming the file
# and the key (nlohmann's type_error once escaped with neither, and the tables were lost).
python3 - "$CRASHED/result.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1])); r['servo'] = 3; json.dump(r, open(sys.argv[1], 'w'))
PY
expect_fail "$CRASHED/result.json: servo: expected an object, got 3" \
  "$ODIL" bench tasks --quick --trials 1 --tasks lift_rack --out "$OUT" --quiet
rm -r "$CRASHED" && cp -r "$WORK/crashed.bak" "$CRASHED"

# A resume with another config is a different benchmark, and the message names the key.
printf 'servo:\n  timeout_s: 30\n' > "$WORK/other.yaml"
expect_fail "config servo.timeout_s was 60, now 30" \
  "$ODIL" bench tasks --quick --trials 1 --tasks lift_rack --out "$OUT" --config "$WORK/other.yaml" --quiet

# Shards: 1/2 and 2/2 of two open-loop trials, merged, give the one-run table. Both use a
# config, which the trial processes must apply (their config.yaml shows it).
printf 'servo:\n  timeout_s: 45\n' > "$WORK/shard.yaml"
"$ODIL" bench tasks --trials 2 --tasks lift_rack --conditions 4dof --methods fgr_icp --shard 1/2 \
  --config "$WORK/shard.yaml" --out "$WORK/s1" --quiet > /dev/null
"$ODIL" bench tasks --trials 2 --tasks lift_rack --conditions 4dof --methods fgr_icp --shard 2/2 \
  --config "$WORK/shard.yaml" --out "$WORK/s2" --quiet > /dev/null
grep -q "^  timeout_s: 45 " "$WORK/s1/config.yaml" || fail "the shard's config.yaml holds --config"
[ "$(grep -rl --include=config.yaml '^  timeout_s: 45 ' "$WORK/s1/trials" | wc -l)" == 1 ] \
  || fail "the trial process did not use --config"
[ "$(find "$WORK/s1/trials" -name result.json | wc -l)" == 1 ] || fail "shard 1/2 ran one trial"
"$ODIL" bench tasks-merge --out "$WORK/merged" "$WORK/s1" "$WORK/s2" > "$WORK/merge.log" 2>&1
python3 - "$WORK/merged/results.json" "$WORK/s1/results.json" <<'PY'
import json, sys
merged = json.load(open(sys.argv[1]))
assert sorted(t['seed'] for t in merged['trials']) == [1, 2], merged['trials']
shard = json.load(open(sys.argv[2]))
assert [t['seed'] for t in shard['trials']] == [1], shard['trials']
PY

# A shard folder with a bad result or a bad bench.json: the merge names the file and the key.
cp -r "$WORK/s1" "$WORK/s1bad"
BAD_RESULT="$WORK/s1bad/trials/lift_rack/4dof/fgr_icp/seed_1/result.json"
python3 - "$BAD_RESULT" <<'PY'
import json, sys
r = json.load(open(sys.argv[1])); r['success'] = 'yes'; json.dump(r, open(sys.argv[1], 'w'))
PY
expect_fail "$BAD_RESULT: success: expected true or false, got \"yes\"" \
  "$ODIL" bench tasks-merge --out "$WORK/m3" "$WORK/s1bad" "$WORK/s2"
python3 - "$WORK/s1bad/bench.json" <<'PY'
import json, sys
m = json.load(open(sys.argv[1])); m['trials'] = 1000000000; json.dump(m, open(sys.argv[1], 'w'))
PY
expect_fail "$WORK/s1bad/bench.json: trials: expected an integer from 1 to 100000, got 1000000000" \
  "$ODIL" bench tasks-merge --out "$WORK/m3" "$WORK/s1bad" "$WORK/s2"
[ ! -e "$WORK/m3" ] || fail "a refused merge left an output folder"

# Bad inputs: one line naming the problem, nothing overwritten.
mkdir -p "$WORK/mine"; echo precious > "$WORK/mine/data.txt"
expect_fail "not an \`odil bench tasks\` folder" "$ODIL" bench tasks --quick --out "$WORK/mine" --quiet
[ "$(cat "$WORK/mine/data.txt")" == precious ] || fail "a user's file was touched"
expect_fail "different benchmark" "$ODIL" bench tasks --trials 3 --tasks lift_rack --out "$OUT" --quiet
expect_fail "--shard 3/2" "$ODIL" bench tasks --shard 3/2 --out "$WORK/x" --quiet
expect_fail "--methods: odil given twice" "$ODIL" bench tasks --methods odil,odil --out "$WORK/x" --quiet
expect_fail "a benchmark has at most 1000000" \
  "$ODIL" bench tasks --trials 100000 --methods odil,fgr_icp,dinobot,robotap --out "$WORK/x" --quiet
expect_fail "unknown task" "$ODIL" bench tasks --tasks no_such_task --out "$WORK/y" --quiet
expect_fail "different benchmark" "$ODIL" bench tasks-merge --out "$WORK/m2" "$WORK/s1" "$OUT"
# --force never empties a folder holding the command's own input (issue 23): here the config.
cp "$WORK/shard.yaml" "$WORK/s1/mine.yaml"
s1_before=$(cd "$WORK/s1" && find . -type f | sort | xargs md5sum)
expect_fail "refusing to empty it with --force: it holds this command's input $WORK/s1/mine.yaml" \
  "$ODIL" bench tasks --trials 3 --tasks lift_rack --methods fgr_icp --config "$WORK/s1/mine.yaml" \
  --out "$WORK/s1" --force --quiet
[ "$(cd "$WORK/s1" && find . -type f | sort | xargs md5sum)" == "$s1_before" ] ||
  fail "a refused --force changed the folder"
# One command per folder: while another holds OUT's lock, bench tasks is refused before it
# looks at (or empties) the folder.
flock -n "$WORK/.s2.lock" sleep 30 > /dev/null 2>&1 &
holder=$!
for _ in $(seq 50); do [ -e "$WORK/.s2.lock" ] && break; sleep 0.1; done
expect_fail "another odil command" \
  "$ODIL" bench tasks --trials 3 --tasks lift_rack --methods fgr_icp --out "$WORK/s2" --force --quiet
pkill -P "$holder" 2> /dev/null || true
wait "$holder" 2> /dev/null || true
[ -s "$WORK/s2/bench.json" ] || fail "a refused bench tasks touched the locked folder"
echo ok
