#!/usr/bin/env bash
# From a fresh clone: install the Debian packages, build, and run the default task end to end:
# record its one demonstration, then one test trial from a new object pose (3-VS to the
# bottleneck, coordinated replay, evaluation). Outputs go to out/quickstart/ (re-running
# replaces that folder, which this script owns). TASK=insert_pencil SEED=2 bash scripts/quickstart.sh
# picks another task or trial.
set -euo pipefail
cd "$(dirname "$0")/.."
TASK="${TASK:-lift_rack}"
SEED="${SEED:-1}"
bash scripts/install-deps.sh
bash scripts/build.sh
OUT=out/quickstart
ODIL=./build/apps/odil/odil
mkdir -p "$OUT"
echo "== rendering the default scene =="
"$ODIL" sim render --out "$OUT/render" --force
echo "== recording the demonstration of $TASK =="
"$ODIL" demo --task "$TASK" --out "$OUT/demo_$TASK" --force
echo "== test trial (seed $SEED) =="
"$ODIL" run --demo "$OUT/demo_$TASK" --out "$OUT/run_${TASK}_$SEED" --seed "$SEED" --force
echo "quickstart: done; see $OUT/ (result.json, steps.csv and key frames in run_${TASK}_$SEED/)"
