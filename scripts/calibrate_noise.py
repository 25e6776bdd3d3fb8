#!/usr/bin/env python3
"""Calibrate the ``strong`` noise regime (issue 14 item 3): support lost under dual noise vs ideal.

Probes (fixed policies, ``qmacn_ros.env.placement``), each on the same episodes (users, noise draws) of
the default profile, the targets the k-means placement of each episode's users:

* ``static``: the UAVs start on their k-means targets and hover all episode (the static k-means
  placement; open loop, wind drifts them away);
* ``open_loop``: from the map centre, the moves of the ideal episode (station keeping by dead
  reckoning, blind to wind and GPS);
* ``closed_loop``: from the map centre, station keeping on the GPS-reported position every step.

Support rate = mean over the 180 steps and the episodes. Loss = 1 - noisy / ideal (same probe, same
episodes). Writes ``docs/results/noise_calibration.json``.

    python scripts/calibrate_noise.py [--episodes 400] [--seed 14] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from qmacn_ros.env import load_env_config, with_noise
from qmacn_ros.env.info import noise_figures
from qmacn_ros.env.placement import fly_to_targets, placement_reference
from qmacn_ros.schema import replace

ROOT = Path(__file__).resolve().parents[1]
PROBES = {"static": {"feedback": False, "start": "targets"},
          "open_loop": {"feedback": False, "start": "centre"},
          "closed_loop": {"feedback": True, "start": "centre"}}
GPS_UNITS_M = (10.0, 30.0, 50.0)
COUPLINGS = (0.5, 0.75, 1.0)


def support(config, seeds, targets, probe: str) -> float:
    return float(fly_to_targets(config, seeds, targets, **PROBES[probe])["support_rate"].mean())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=str(ROOT / "config" / "default.yaml"))
    parser.add_argument("--episodes", type=int, default=400)
    parser.add_argument("--seed", type=int, default=14)
    parser.add_argument("--out", default=str(ROOT / "docs" / "results" / "noise_calibration.json"))
    args = parser.parse_args(argv)
    start = time.time()
    cfg = load_env_config(args.config)
    seeds = np.random.default_rng(args.seed).integers(0, 2**63 - 1, size=args.episodes)
    targets = placement_reference(cfg, seeds, "kmeans", args.seed)["uav_xy"]
    ideal = {p: support(with_noise(cfg, "none"), seeds, targets, p) for p in PROBES}
    rows = []

    def record(regime: str, mode: str, config, **extra) -> dict:
        row = {"regime": regime, "mode": mode, **extra}
        for p in PROBES:
            value = support(config, seeds, targets, p)
            row[p] = {"support_rate": value, "loss": 1.0 - value / ideal[p]}
        rows.append(row)
        print(json.dumps(row), flush=True)
        return row

    for mode in ("state", "action", "dual"):
        record("paper", mode, with_noise(cfg, mode, "paper"))
        record("strong", mode, with_noise(cfg, mode, "strong"))
    for unit in GPS_UNITS_M:
        for coupling in COUPLINGS:
            c = with_noise(cfg, "dual", "strong")
            c = replace(c, "env", noise=replace(c.noise, "env.noise",
                                                strong={"gps_unit_m": unit, "wind_coupling": coupling}))
            record("grid", "dual", c, gps_unit_m=unit, wind_coupling=coupling)
    strong = with_noise(cfg, "dual", "strong")
    result = {
        "script": "scripts/calibrate_noise.py", "config": str(Path(args.config).resolve().relative_to(ROOT)),
        "episodes": args.episodes, "seed": args.seed, "targets": "kmeans (best of 8 k-means++ restarts)",
        "probes": {k: v for k, v in PROBES.items()},
        "paper_regime": noise_figures(with_noise(cfg, "dual", "paper").noise),
        "strong_regime": noise_figures(strong.noise),
        "ideal": ideal, "rows": rows, "seconds": round(time.time() - start, 1),
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
