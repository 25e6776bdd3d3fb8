#!/bin/bash
# Experiment 11 (#27 item 6) in the background, resumable: docs/results/scale_5seeds/PLAN.md.
#
#   EXP11_COMMIT=<commit> nohup setsid scripts/exp11-driver.sh >> /work/exp11-runs/driver.log 2>&1 &
#
# Runs the profiles of docs/results/scale_5seeds/m8 then m16 with qmacn-experiment --jobs 2 on a snapshot of
# the code of EXP11_COMMIT (git archive into EXP11_CODE, made once; later calls reuse it, so later commits to
# main do not touch the runs), into EXP11_OUT/m8 and EXP11_OUT/m16. After each profile it packs the runs into
# EXP11_RESULTS/mM (raw.tar.xz) and rebuilds that report; nothing is committed. Called again with the same
# folders it resumes: finished runs are skipped, interrupted ones continue from their last checkpoint.
# EXP11_TINY=1 (a smoke test only): 2 episodes, 2 seeds, 2 evaluation episodes.
set -u
MAIN=$(cd "$(dirname "$0")/.." && pwd)
CODE=${EXP11_CODE:-/work/exp11-code}
OUT=${EXP11_OUT:-/work/exp11-runs}
RESULTS=${EXP11_RESULTS:-$MAIN/docs/results/scale_5seeds}
PROFILES=${EXP11_PROFILES:-"m8 m16"}
if [ ! -d "$CODE/qmacn_ros" ]; then
  [ -n "${EXP11_COMMIT:-}" ] || { echo "exp11: set EXP11_COMMIT (the commit to snapshot into $CODE)" >&2; exit 2; }
  mkdir -p "$CODE" && git -C "$MAIN" archive "$EXP11_COMMIT" | tar -x -C "$CODE" || exit 2
  echo "$EXP11_COMMIT" > "$CODE/COMMIT"
fi
source "$MAIN/scripts/env.sh" >/dev/null 2>&1
export PYTHONPATH=$CODE${PYTHONPATH:+:$PYTHONPATH}
cd "$CODE" || exit 2
echo "exp11: code $(cat "$CODE/COMMIT" 2>/dev/null) from $(python -c 'import qmacn_ros; print(qmacn_ros.__file__)')"
mkdir -p "$OUT"
for m in $PROFILES; do
  profile=$CODE/docs/results/scale_5seeds/$m/profile.yaml
  if [ "${EXP11_TINY:-0}" = 1 ]; then
    python - "$profile" "$OUT/$m.tiny.yaml" <<'PY' || exit 2
import sys, yaml
d = yaml.safe_load(open(sys.argv[1]))
d["experiment"].update(episodes=2, seeds=2, inference_episodes=2)
yaml.safe_dump(d, open(sys.argv[2], "w"), sort_keys=False)
PY
    profile=$OUT/$m.tiny.yaml
  fi
  echo "exp11: $m start $(date -Is)"
  python -m qmacn_ros.experiments.experiment_cli --config "$profile" --out "$OUT/$m" --jobs 2 --no-progress \
    || { echo "exp11: $m failed rc=$? $(date -Is)"; exit 1; }
  echo "exp11: $m trained $(date -Is)"
  mkdir -p "$RESULTS/$m"
  [ "${EXP11_TINY:-0}" = 1 ] && cp "$profile" "$RESULTS/$m/profile.yaml" \
    && cp "$CODE/docs/results/scale_5seeds/$m/claims.yaml" "$RESULTS/$m/"
  python -m qmacn_ros.experiments.results_cli pack "$OUT/$m" "$RESULTS/$m" \
    && python -m qmacn_ros.experiments.results_cli rebuild "$RESULTS/$m" \
    || { echo "exp11: $m pack/rebuild failed $(date -Is)"; exit 1; }
  echo "exp11: $m packed and rebuilt $(date -Is)"
done
echo "exp11: done $(date -Is)"
