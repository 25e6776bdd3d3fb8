#!/bin/bash
# The device/engine-noise study of Experiment 12's 20 trained QMACN fleets (#28 item 3) in the background,
# resumable across sessions: config/hardware_20seeds.yaml, docs/quantum.md "The 20 seeds on devices".
#
#   HW20_COMMIT=<commit> nohup setsid scripts/hardware20-driver.sh >> /work/hw20-runs/driver.log 2>&1 &
#
# Runs `qmacn-hardware eval --resume` over the 20 final checkpoints of
# docs/results/main_20seeds/trained/qmacn_final.tar.xz (seeds 400-419, in order) on a snapshot of the code
# of HW20_COMMIT (git archive into HW20_CODE, made once), into HW20_OUT: one result file per fleet under
# HW20_OUT/policies, and eval.json/md/png of the fleets done so far after each one. A missing HW20_OUT
# first takes the per-fleet files already committed in HW20_RESULTS/policies, so a later session goes on
# where the committed ones end. Nothing is committed: copy HW20_OUT's eval.* and policies/ into
# HW20_RESULTS to commit the fleets done. HW20_SEEDS (e.g. "$(seq 410 419)") runs a subset: two drivers on
# disjoint subsets and the same HW20_OUT use both cores (each rewrites eval.* from its own fleets; a last
# call with every seed and every file there rebuilds them from all).
set -u
MAIN=$(cd "$(dirname "$0")/.." && pwd)
CODE=${HW20_CODE:-/work/hw20-code}
OUT=${HW20_OUT:-/work/hw20-runs/study}
TRAINED=${HW20_TRAINED:-/work/hw20-runs/trained}
RESULTS=${HW20_RESULTS:-$MAIN/docs/results/hardware_20seeds}
if [ ! -d "$CODE/qmacn_ros" ]; then
  [ -n "${HW20_COMMIT:-}" ] || { echo "hw20: set HW20_COMMIT (the commit to snapshot into $CODE)" >&2; exit 2; }
  mkdir -p "$CODE" && git -C "$MAIN" archive "$HW20_COMMIT" | tar -x -C "$CODE" || exit 2
  echo "$HW20_COMMIT" > "$CODE/COMMIT"
fi
source "$MAIN/scripts/env.sh" >/dev/null 2>&1 || { echo "hw20: run scripts/setup.sh first" >&2; exit 2; }
if [ ! -d "$TRAINED/qmacn" ]; then
  mkdir -p "$TRAINED" && tar -C "$TRAINED" -xJf "$MAIN/docs/results/main_20seeds/trained/qmacn_final.tar.xz" || exit 2
fi
if [ ! -d "$OUT" ] && [ -d "$RESULTS/policies" ]; then
  mkdir -p "$OUT/policies" && cp "$RESULTS"/policies/*.json "$OUT/policies/" 2>/dev/null
fi
policies=()
for seed in ${HW20_SEEDS:-$(seq 400 419)}; do policies+=(--policy "$TRAINED/qmacn/seed$seed/final.pt"); done
echo "hw20: code $(cat "$CODE/COMMIT") start $(date -Is)"
(cd "$CODE" && PYTHONPATH=$CODE${PYTHONPATH:+:$PYTHONPATH} python -m qmacn_ros.experiments.hardware_cli eval \
    --config "$CODE/config/hardware_20seeds.yaml" --resume --out "$OUT" "${policies[@]}") \
  || { echo "hw20: failed rc=$? $(date -Is)"; exit 1; }
echo "hw20: done $(date -Is)"
