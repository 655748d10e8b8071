#!/usr/bin/env bash
# The libFuzzer targets (tests/fuzz/, one per reader of user files; docs/bad-inputs.md "Fuzzing"),
# built with clang in build-fuzz/ (-DODIL_FUZZ=ON: ASan + UBSan + coverage; cmake/Fuzz.cmake).
# Every run fails on the first crash, sanitizer report, exception other than the reader's
# documented one, leak, timeout or out-of-memory, printing the input (path, base64, hex dump).
#
#   bash scripts/fuzz.sh [TARGET...]
#       CI mode (scripts/test.sh): each target for ODIL_FUZZ_SECONDS (default 60) from a copy of
#       its committed seeds, tests/fuzz/corpus/<target>/ and tests/fuzz/findings/<target>/ (never
#       written). ODIL_FUZZ_SECONDS=0 only replays the seeds, once.
#   bash scripts/fuzz.sh --long [TARGET...]
#       Grows the kept corpora build-fuzz/long/<target>/corpus/ (seeded from the committed ones):
#       each target until ODIL_FUZZ_RUNS executions (default 1000000) or ODIL_FUZZ_SECONDS
#       (default 14400, 4 h), ODIL_JOBS targets at once (default: the number of cores). Resumable:
#       run it again and each target continues from its grown corpus; every run appends its
#       figures to build-fuzz/long/<target>/runs.tsv, and the script prints the totals.
#   bash scripts/fuzz.sh --merge [TARGET...]
#       Adds to the committed corpus the fewest inputs of the kept corpus that reach the coverage
#       edges it lacks (libFuzzer -set_cover_merge=1 -use_counters=0; inputs already committed
#       stay), so that CI starts from what the long runs found. Commit tests/fuzz/corpus/ after.
#   ODIL_FUZZ_NO_BUILD=1 skips the build step (the binaries in build-fuzz/ are used as they are).
#   ODIL_FUZZ_TMP=/dev/shm puts the harnesses' temporary folders on that file system (default:
#   the run's own folder under build-fuzz/); on tmpfs the file-writing targets run ~20 % faster.
#   build-fuzz/tests/fuzz/<target> INPUT        # replay one input
#   ODIL_FUZZ_VERBOSE=1 build-fuzz/tests/fuzz/<target> INPUT...   # print each input's outcome
#
# TARGET defaults to every tests/fuzz/fuzz_*.cmake. To keep a finding: minimise it
# (build-fuzz/tests/fuzz/<target> -minimize_crash=1 -runs=10000 INPUT), copy it into
# tests/fuzz/findings/<target>/, fix the reader; the ctest test fuzz.replay.<target> then reruns it.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR="${ODIL_FUZZ_BUILD_DIR:-build-fuzz}"
JOBS="${ODIL_JOBS:-$(nproc)}"
MODE=ci
case "${1:-}" in
  --long) MODE=long; shift ;;
  --merge) MODE=merge; shift ;;
  -h|--help) sed -n '2,29p' "$0"; exit 0 ;;
esac
TARGETS=("$@")
if [ ${#TARGETS[@]} -eq 0 ]; then
  for f in tests/fuzz/fuzz_*.cmake; do TARGETS+=("$(basename "$f" .cmake)"); done
fi
for target in "${TARGETS[@]}"; do
  if [ ! -f "tests/fuzz/$target.cmake" ]; then
    echo "fuzz: unknown target '$target' (targets: $(cd tests/fuzz && ls fuzz_*.cmake | sed 's/\.cmake$//' | tr '\n' ' '))" >&2
    exit 2
  fi
done
if [ "$MODE" = long ]; then
  FUZZ_SECONDS="${ODIL_FUZZ_SECONDS:-14400}"
  FUZZ_RUNS="${ODIL_FUZZ_RUNS:-1000000}"
else
  FUZZ_SECONDS="${ODIL_FUZZ_SECONDS:-60}"
  FUZZ_RUNS=""
fi

# Largest input the mutator makes: a recorded demo.yaml is ~6 KB, a built-in task file ~6 KB;
# 16 KB leaves room for companion sections (a few CSV rows, a tiny PNG) without letting the
# mutator grow inputs that only slow it down.
MAX_LEN=16384
# A good input takes milliseconds (~1 ms for a task file, a few for a whole demo); 10 s is a hang.
TIMEOUT_S=10
# The harnesses hold a few 8x6 images; the parsers nothing large. 2 GB (libFuzzer's default)
# is far above what a correct run needs and below what a 2-core CI machine has.
RSS_LIMIT_MB=2048

GEN=()
if command -v ninja >/dev/null; then GEN=(-G Ninja); fi
if [ ! -f "$BUILD_DIR/CMakeCache.txt" ]; then
  # -O1 as in the ASan unit-test build (scripts/test.sh): assertions (Eigen bounds checks) stay
  # on and the instrumented code runs several times faster than at -O0. No unit tests: the
  # fuzz targets are all this folder builds.
  CC="${ODIL_FUZZ_CC:-clang-14}" CXX="${ODIL_FUZZ_CXX:-clang++-14}" \
    cmake -S . -B "$BUILD_DIR" "${GEN[@]}" -DCMAKE_BUILD_TYPE=Debug \
    -DCMAKE_C_FLAGS_DEBUG="-g -O1" -DCMAKE_CXX_FLAGS_DEBUG="-g -O1" \
    -DODIL_FUZZ=ON -DODIL_BUILD_TESTS=OFF
fi
if [ "${ODIL_FUZZ_NO_BUILD:-0}" = 1 ]; then
  # Fuzz the binaries as they are (e.g. while another build runs in the same folder).
  for target in "${TARGETS[@]}"; do
    [ -x "$BUILD_DIR/tests/fuzz/$target" ] || { echo "fuzz: $BUILD_DIR/tests/fuzz/$target not built" >&2; exit 2; }
  done
else
  echo "== fuzz: building ${TARGETS[*]} in $BUILD_DIR =="
  build_start=$(date +%s)
  cmake --build "$BUILD_DIR" -j "$JOBS" --target "${TARGETS[@]}"
  echo "fuzz: build took $(($(date +%s) - build_start)) s"
fi

export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:strict_string_checks=1:symbolize=1"
export LSAN_OPTIONS="suppressions=$PWD/scripts/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"

# seeds TARGET: the committed seed folders of a target that exist.
seeds() {
  for d in "tests/fuzz/corpus/$1" "tests/fuzz/findings/$1"; do
    if [ -d "$d" ]; then echo "$d"; fi
  done
}
count_files() { if [ $# -eq 0 ]; then echo 0; else find "$@" -type f | wc -l; fi; }

# fuzz_args TARGET WORK: the libFuzzer options every mode shares.
fuzz_args() {
  local args=(-max_len=$MAX_LEN -timeout=$TIMEOUT_S -rss_limit_mb=$RSS_LIMIT_MB
              -artifact_prefix="$2/artifacts/" -print_final_stats=1)
  if [ -f "tests/fuzz/$1.dict" ]; then args+=(-dict="tests/fuzz/$1.dict"); fi
  printf '%s\n' "${args[@]}"
}

# summarize TARGET LOG: the run's figures (executions, rate, memory, coverage) from its log.
summarize() {
  grep -E "^stat::(number_of_executed_units|average_exec_per_sec|peak_rss_mb)" "$2" \
    | sed "s/^/fuzz: $1: /" || true
  grep -E "^#[0-9]+[[:space:]]+(DONE|INITED)" "$2" | tail -n 1 | sed "s/^/fuzz: $1: /" || true
}

# check_run TARGET WORK RC: prints the failure (log tail, the inputs that failed) if there was one.
check_run() {
  local target=$1 work=$2 rc=$3 artifacts
  artifacts=$(find "$work/artifacts" -type f | sort)
  if [ "$rc" -eq 0 ] && [ -z "$artifacts" ]; then return 0; fi
  echo "fuzz: $target FAILED (exit code $rc); the end of its log ($work/log.txt):"
  tail -n 60 "$work/log.txt"
  for a in $artifacts; do
    echo "fuzz: $target: input that failed: $a ($(stat -c %s "$a") bytes)"
    echo "--- base64 ---"
    base64 -w 100 "$a"
    echo "--- hex (first 1 KB) ---"
    head -c 1024 "$a" | od -A d -t x1z -v
  done
  echo "fuzz: replay with: $BUILD_DIR/tests/fuzz/$target <input>"
  return 1
}

# run_one TARGET WORK CORPUS [extra libFuzzer args]: one fuzzing run; its log is WORK/log.txt.
run_one() {
  local target=$1 work=$2 corpus=$3
  shift 3
  local binary="$BUILD_DIR/tests/fuzz/$target" args rc=0
  mapfile -t args < <(fuzz_args "$target" "$work")
  local tmp="$PWD/$work/tmp"
  if [ -n "${ODIL_FUZZ_TMP:-}" ]; then tmp="$ODIL_FUZZ_TMP/odil-fuzz.$target.$$"; fi
  rm -rf "$work/artifacts" "$tmp"
  mkdir -p "$work/artifacts" "$tmp"
  # Harnesses' temporary folders go under $tmp, removed here even after a crash. stdin is
  # /dev/null so that a path such as /dev/stdin in an input cannot block.
  TMPDIR="$tmp" "$binary" "$corpus" "${args[@]}" "$@" </dev/null >"$work/log.txt" 2>&1 \
    || rc=$?
  rm -rf "$tmp"
  return $rc
}

failed=0
case "$MODE" in
ci)
  for target in "${TARGETS[@]}"; do
    work="$BUILD_DIR/fuzz-run/$target"
    rm -rf "$work"
    mkdir -p "$work/corpus"
    mapfile -t seed_dirs < <(seeds "$target")
    for d in "${seed_dirs[@]}"; do cp -r "$d/." "$work/corpus/"; done
    n_seeds=$(count_files "${seed_dirs[@]}")
    extra=(-runs=0)
    if [ "$FUZZ_SECONDS" -gt 0 ]; then extra=(-max_total_time="$FUZZ_SECONDS"); fi
    echo "== fuzz: $target for ${FUZZ_SECONDS} s from $n_seeds seeds =="
    rc=0
    run_one "$target" "$work" "$work/corpus" "${extra[@]}" || rc=$?
    summarize "$target" "$work/log.txt"
    echo "fuzz: $target: corpus grew from $n_seeds to $(count_files "$work/corpus") inputs"
    check_run "$target" "$work" "$rc" || failed=1
  done
  ;;
long)
  # One process per target, ODIL_JOBS of them at once; each appends a line to its runs.tsv.
  long_one() {
    local target=$1 dir="$BUILD_DIR/long/$1" rc=0 runs rate cov ft
    mkdir -p "$dir/corpus"
    # New committed seeds (and findings) join the kept corpus; nothing in it is replaced.
    mapfile -t seed_dirs < <(seeds "$target")
    for d in "${seed_dirs[@]}"; do cp -rn "$d/." "$dir/corpus/"; done
    run_one "$target" "$dir" "$dir/corpus" -runs="$FUZZ_RUNS" -max_total_time="$FUZZ_SECONDS" || rc=$?
    runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$dir/log.txt")
    rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$dir/log.txt")
    cov=$(grep -oE "cov: [0-9]+" "$dir/log.txt" | tail -n 1 | cut -d' ' -f2 || true)
    ft=$(grep -oE "ft: [0-9]+" "$dir/log.txt" | tail -n 1 | cut -d' ' -f2 || true)
    cp "$dir/log.txt" "$dir/log-$(date -u +%Y%m%dT%H%M%SZ).txt"
    printf '%s\t%s\t%s\t%s\t%s\t%s\t%s\n' "$(date -u +%FT%TZ)" "${runs:-0}" "${rate:-0}" \
      "${cov:-?}" "${ft:-?}" "$(count_files "$dir/corpus")" "$rc" >>"$dir/runs.tsv"
    return $rc
  }
  echo "== fuzz --long: ${TARGETS[*]}: up to $FUZZ_RUNS executions or $FUZZ_SECONDS s each," \
       "$JOBS at once, corpora in $BUILD_DIR/long/ =="
  declare -A pid_of=()
  for target in "${TARGETS[@]}"; do
    while [ "$(jobs -rp | wc -l)" -ge "$JOBS" ]; do wait -n || true; done
    echo "fuzz: $target: started ($(date -u +%TZ))"
    long_one "$target" &
    pid_of[$target]=$!
  done
  for target in "${TARGETS[@]}"; do
    rc=0
    wait "${pid_of[$target]}" || rc=$?
    dir="$BUILD_DIR/long/$target"
    summarize "$target" "$dir/log.txt"
    total=$(awk -F'\t' '{s += $2} END {print s + 0}' "$dir/runs.tsv")
    echo "fuzz: $target: $(wc -l <"$dir/runs.tsv") runs, $total executions in all," \
         "kept corpus $(count_files "$dir/corpus") inputs ($dir/runs.tsv)"
    # 72 is libFuzzer's exit code after SIGINT (Ctrl-C, or a stop at a target count): the run
    # ended early and is resumable, which is not a finding unless it left an input behind.
    if [ "$rc" -eq 72 ] && [ -z "$(find "$dir/artifacts" -type f)" ]; then
      echo "fuzz: $target: interrupted (SIGINT); run the same command again to resume"
      rc=0
    fi
    check_run "$target" "$dir" "$rc" || failed=1
  done
  ;;
merge)
  for target in "${TARGETS[@]}"; do
    kept="$BUILD_DIR/long/$target/corpus"
    committed="tests/fuzz/corpus/$target"
    if [ ! -d "$kept" ]; then
      echo "fuzz: $target: no kept corpus in $kept (run --long first)" >&2
      failed=1
      continue
    fi
    mkdir -p "$committed"
    work="$BUILD_DIR/merge/$target"
    before=$(count_files "$committed")
    rc=0
    # Edges only (no hit-count buckets) and a greedy set cover: the fewest inputs that reach
    # every edge the kept corpus reaches and the committed one does not. Merging by libFuzzer's
    # features instead kept a thousand files for one target.
    run_one "$target" "$work" "$committed" "$kept" -set_cover_merge=1 -use_counters=0 || rc=$?
    grep -E "^MERGE-OUTER: [0-9]+ new files|^MERGE-OUTER: .*new coverage edges" "$work/log.txt" \
      | sed "s/^/fuzz: $target: /" || true
    echo "fuzz: $target: committed corpus $before -> $(count_files "$committed") inputs" \
         "($(du -sk "$committed" | cut -f1) KB)"
    check_run "$target" "$work" "$rc" || failed=1
  done
  ;;
esac
if [ "$failed" -ne 0 ]; then
  echo "fuzz: FAILED"
  exit 1
fi
echo "fuzz: all targets passed"
