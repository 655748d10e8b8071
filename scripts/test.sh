#!/usr/bin/env bash
# Installs dependencies, builds odil and runs the whole test suite:
#   1. the full suite (unit + simulation + CLI tests) on an optimised build with -Werror;
#   2. the unit tests (all but the simulation and CLI ones) again under AddressSanitizer +
#      UndefinedBehaviorSanitizer;
#   3. every fuzz target, one per reader of user files (libFuzzer, clang), 60 s each from the
#      committed corpus (scripts/fuzz.sh, docs/bad-inputs.md). The unit tests of steps 1 and 2
#      already replayed that corpus and every finding (ctest fuzz.replay.*).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
JOBS="${ODIL_JOBS:-$(nproc)}"

echo "== build (RelWithDebInfo, -Werror) =="
ODIL_BUILD_DIR=build bash scripts/build.sh -DODIL_WERROR=ON
echo "== test suite =="
ctest --test-dir build --output-on-failure -j "$JOBS" --timeout 600

echo "== unit tests under ASan + UBSan =="
# -O1 keeps assertions (Eigen bounds checks) while running several times faster than -O0.
ODIL_BUILD_DIR=build-asan bash scripts/build.sh -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="-g -O1" \
  -DODIL_SANITIZE=ON \
  -DODIL_WERROR=ON
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:strict_string_checks=1"
export LSAN_OPTIONS="suppressions=$PWD/scripts/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
# Simulation and CLI tests are left out here: Mesa's llvmpipe leaks JIT-compiled code that
# LeakSanitizer cannot attribute to a library (docs/rendering.md), and they are slow under ASan.
ctest --test-dir build-asan --output-on-failure -j "$JOBS" --timeout 900 -L unit -LE "sim|cli"

echo "== fuzzers (libFuzzer + ASan + UBSan) =="
# A clang build of the fuzz targets only and 60 s per target (both printed by scripts/fuzz.sh).
ODIL_FUZZ_SECONDS="${ODIL_FUZZ_SECONDS:-60}" bash scripts/fuzz.sh
