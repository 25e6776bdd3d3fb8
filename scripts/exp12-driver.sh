#!/bin/bash
# Experiment 12 (#28 item 1) in the background, resumable: docs/results/main_20seeds/profile.yaml's parts.
#
#   START=3 nohup setsid scripts/exp12-driver.sh >> /work/exp12-runs/driver.log 2>&1 &
#
# Runs parts START..END (default 3..4) of docs/results/main_20seeds with qmacn-experiment --jobs 2 on a
# snapshot of the code of commit 82a7e75 (the commit that pre-registered the experiment: git archive into
# EXP12_CODE, made once), into EXP12_OUT. Part P's profile is the committed profile with the benchmarks of
# parts 1..P (a prefix of its list, so the folder's plan only grows). A missing EXP12_OUT is first restored
# from the committed archive (qmacn-results unpack), so the parts already committed are not run again.
# After each part it packs the folder into EXP12_PACK (raw.tar.xz) and rebuilds that report with the code
# of this checkout; nothing is committed (copy EXP12_PACK into docs/results/main_20seeds to commit a part).
# Called again with the same folders it resumes: finished runs are skipped, interrupted ones continue from
# their last checkpoint.
set -u
MAIN=$(cd "$(dirname "$0")/.." && pwd)
COMMIT=82a7e75e8afabc89a90e450e05091b8745911e22
CODE=${EXP12_CODE:-/work/exp12-code}
OUT=${EXP12_OUT:-/work/exp12-runs/main_20seeds}
PACK=${EXP12_PACK:-/work/exp12-runs/pack}
COMMITTED=$MAIN/docs/results/main_20seeds
START=${START:-3}
END=${END:-4}
PARTS=("" "qmacn cmarl random" "mlp_bounded qmacn_mlp_critic" "cmarl_w64 qmacn_constant_critic"
       "qmacn_state qmacn_action qmacn_dual")
if [ ! -d "$CODE/qmacn_ros" ]; then
  mkdir -p "$CODE" && git -C "$MAIN" archive "$COMMIT" | tar -x -C "$CODE" || exit 2
  echo "$COMMIT" > "$CODE/COMMIT"
fi
source "$MAIN/scripts/env.sh" >/dev/null 2>&1 || { echo "exp12: run scripts/setup.sh first" >&2; exit 2; }
if [ ! -d "$OUT" ]; then
  python -m qmacn_ros.experiments.results_cli unpack "$COMMITTED" "$OUT" || exit 2
fi
mkdir -p "$PACK"
for ((part = START; part <= END; part++)); do
  benchmarks=""
  for ((p = 1; p <= part; p++)); do benchmarks="$benchmarks ${PARTS[$p]}"; done
  profile=$OUT/../part$part.yaml
  python - "$CODE/docs/results/main_20seeds/profile.yaml" "$profile" $benchmarks <<'PY' || exit 2
import sys, yaml
d = yaml.safe_load(open(sys.argv[1]))
wanted = sys.argv[3:]
assert d["experiment"]["benchmarks"][:len(wanted)] == wanted, "parts must be a prefix of the benchmarks"
d["experiment"]["benchmarks"] = wanted
yaml.safe_dump(d, open(sys.argv[2], "w"), sort_keys=False)
PY
  echo "exp12: part $part ($benchmarks) start $(date -Is)"
  (cd "$CODE" && PYTHONPATH=$CODE${PYTHONPATH:+:$PYTHONPATH} python -m qmacn_ros.experiments.experiment_cli \
      --config "$profile" --out "$OUT" --jobs 2 --no-progress) \
    || { echo "exp12: part $part failed rc=$? $(date -Is)"; exit 1; }
  echo "exp12: part $part trained $(date -Is)"
  cp "$COMMITTED/profile.yaml" "$COMMITTED/claims.yaml" "$PACK/"
  python -m qmacn_ros.experiments.results_cli pack "$OUT" "$PACK" \
    && python -m qmacn_ros.experiments.results_cli rebuild "$PACK" \
    || { echo "exp12: part $part pack/rebuild failed $(date -Is)"; exit 1; }
  echo "exp12: part $part packed and rebuilt into $PACK $(date -Is)"
done
echo "exp12: done $(date -Is)"
