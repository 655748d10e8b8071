#!/usr/bin/env bash
# Builds the libFuzzer targets with clang (build-fuzz/, -DODIL_FUZZ=ON: ASan + UBSan + coverage;
# cmake/Fuzz.cmake, tests/fuzz/) and fuzzes each for ODIL_FUZZ_SECONDS (default 60) seconds, one
# after the other, starting from a copy of its committed seed corpus tests/fuzz/corpus/<target>/
# (the committed corpus is never written). Fails on the first crash, sanitizer report, uncaught
# non-ConfigError exception, leak, timeout or out-of-memory, printing the input that caused it
# (path, base64 and a hex dump). ODIL_FUZZ_SECONDS=0 runs only the seed corpus, once.
#
#   bash scripts/fuzz.sh                       # both targets
#   ODIL_FUZZ_SECONDS=600 bash scripts/fuzz.sh fuzz_task_parser
#   build-fuzz/tests/fuzz/fuzz_demo_loader CRASH_FILE    # replay one input
#
# docs/bad-inputs.md lists what was found and what every bad input gets.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR="${ODIL_FUZZ_BUILD_DIR:-build-fuzz}"
FUZZ_SECONDS="${ODIL_FUZZ_SECONDS:-60}"
JOBS="${ODIL_JOBS:-$(nproc)}"
TARGETS=("$@")
if [ ${#TARGETS[@]} -eq 0 ]; then TARGETS=(fuzz_demo_loader fuzz_task_parser); fi

# Largest input the mutator makes: a recorded demo.yaml is ~6 KB, a built-in task file ~6 KB;
# 16 KB leaves room for companion sections (a few CSV rows, a tiny PNG) without letting the
# mutator grow inputs that only slow it down.
MAX_LEN=16384
# A good input takes milliseconds (~1 ms for a task file, a few for a whole demo); 10 s is a hang.
TIMEOUT_S=10
# The demo harness holds a few 8x6 images; the parsers nothing large. 2 GB (libFuzzer's default)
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
echo "== fuzz: building ${TARGETS[*]} in $BUILD_DIR =="
build_start=$(date +%s)
cmake --build "$BUILD_DIR" -j "$JOBS" --target "${TARGETS[@]}"
echo "fuzz: build took $(($(date +%s) - build_start)) s"

export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:strict_string_checks=1:symbolize=1"
export LSAN_OPTIONS="suppressions=$PWD/scripts/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"

failed=0
for target in "${TARGETS[@]}"; do
  corpus_src="tests/fuzz/corpus/$target"
  binary="$BUILD_DIR/tests/fuzz/$target"
  work="$BUILD_DIR/fuzz-run/$target"
  rm -rf "$work"
  mkdir -p "$work/corpus" "$work/artifacts" "$work/tmp"
  cp -r "$corpus_src/." "$work/corpus/"
  args=("$work/corpus" -max_len=$MAX_LEN -timeout=$TIMEOUT_S -rss_limit_mb=$RSS_LIMIT_MB
        -artifact_prefix="$work/artifacts/" -print_final_stats=1)
  if [ -f "tests/fuzz/$target.dict" ]; then args+=(-dict="tests/fuzz/$target.dict"); fi
  if [ "$FUZZ_SECONDS" -gt 0 ]; then args+=(-max_total_time="$FUZZ_SECONDS"); else args+=(-runs=0); fi
  echo "== fuzz: $target for ${FUZZ_SECONDS} s from $(find "$corpus_src" -type f | wc -l) seeds =="
  # The harness's temporary demo folders go under $work/tmp, removed here even after a crash.
  # stdin is /dev/null so that a path such as /dev/stdin in an input cannot block.
  rc=0
  TMPDIR="$PWD/$work/tmp" "$binary" "${args[@]}" </dev/null >"$work/log.txt" 2>&1 || rc=$?
  rm -rf "$work/tmp"
  grep -E "^stat::(number_of_executed_units|average_exec_per_sec|peak_rss_mb)|^Done " \
    "$work/log.txt" | sed "s/^/fuzz: $target: /" || true
  echo "fuzz: $target: corpus grew from $(find "$corpus_src" -type f | wc -l) to" \
    "$(find "$work/corpus" -type f | wc -l) inputs"
  artifacts=$(find "$work/artifacts" -type f | sort)
  if [ "$rc" -ne 0 ] || [ -n "$artifacts" ]; then
    failed=1
    echo "fuzz: $target FAILED (exit code $rc); the end of its log ($work/log.txt):"
    tail -n 60 "$work/log.txt"
    for a in $artifacts; do
      echo "fuzz: $target: input that failed: $a ($(stat -c %s "$a") bytes)"
      echo "--- base64 ---"
      base64 -w 100 "$a"
      echo "--- hex (first 1 KB) ---"
      head -c 1024 "$a" | od -A d -t x1z -v
    done
    echo "fuzz: replay with: $binary <input>"
  fi
done
if [ "$failed" -ne 0 ]; then
  echo "fuzz: FAILED"
  exit 1
fi
echo "fuzz: all targets passed"
