#!/usr/bin/env python3
"""The user-blind ceiling (issue 14 item 5): service of static placements on the default profile.

On the same episodes (users of ``MobileAccessEnv`` for each episode seed), with the package's own
``evaluate_placement`` (full link model, hovering fleets): k-means of each episode's users (an oracle:
the actors never see the users), uniformly random placements, 2x2 tilings at several offsets from the
edges (the issue's 600 m and the optimised ``best_tiling``), the random walk; and the best tiling
flown from the map centre by closed-loop station keeping (the ceiling with the transit included), ideal
and under the strong dual noise regime. Writes ``docs/results/placement_ceiling.json``.

    python scripts/placement_ceiling.py [--episodes 400] [--seed 5]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from qmacn_ros.env import EnvConfig, MobileAccessEnv, StepInfo, load_env_config, with_noise
from qmacn_ros.env.placement import (
    best_tiling,
    evaluate_placement,
    fly_to_targets,
    placement_reference,
    tiling_placement,
)

ROOT = Path(__file__).resolve().parents[1]


def summary(values: np.ndarray) -> dict:
    v = np.asarray(values, dtype=float)
    return {"mean": float(v.mean()), "sem": float(v.std(ddof=1) / np.sqrt(len(v)))}


def parse_args(argv: list[str] | None, description: str, out: Path) -> argparse.Namespace:
    """--config, --episodes, --seed, --out (also bench/kmeans_placement.py's: the same episodes)."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--config", default=str(ROOT / "config" / "default.yaml"))
    parser.add_argument("--episodes", type=int, default=400)
    parser.add_argument("--seed", type=int, default=5)
    parser.add_argument("--out", default=str(out))
    return parser.parse_args(argv)


def episodes(args: argparse.Namespace) -> tuple[EnvConfig, np.ndarray, MobileAccessEnv, StepInfo]:
    """The ideal profile, the episode seeds, a batched env over them and its reset's info (the users)."""
    cfg = with_noise(load_env_config(args.config), "none")
    seeds = np.random.default_rng(args.seed).integers(0, 2**63 - 1, size=args.episodes)
    env = MobileAccessEnv(cfg, len(seeds))
    return cfg, seeds, env, env.reset(episode_seeds=seeds).info


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv, __doc__.splitlines()[0], ROOT / "docs" / "results" / "placement_ceiling.json")
    start = time.time()
    cfg, seeds, env, info = episodes(args)
    users = (info.user_xy, info.requested_rate_mbps, info.traffic_class)
    rows: dict[str, dict] = {}

    def hover(name: str, xy: np.ndarray) -> None:
        out = evaluate_placement(cfg, np.broadcast_to(xy, (len(seeds), *xy.shape[-2:])), *users)
        rows[name] = {"support_rate": summary(out["support_rate"]), "reward_per_step": summary(out["reward"])}

    def row(support: np.ndarray, reward: np.ndarray) -> dict:
        return {"support_rate": summary(support), "reward_per_step": summary(reward)}

    for method in ("kmeans", "random"):
        out = placement_reference(cfg, seeds, method, args.seed)
        rows[method] = row(out["support_rate"], out["reward"])
    best = best_tiling(cfg)
    sweep = {}
    for offset in (400.0, 500.0, 600.0, 618.0, 700.0, 750.0, 800.0, 882.0, 950.0, 1000.0):
        xy = tiling_placement(cfg, (offset, offset))
        out = evaluate_placement(cfg, np.broadcast_to(xy, (len(seeds), *xy.shape)), *users)
        sweep[f"{offset:g}"] = float(out["support_rate"].mean())
    hover("tiling_600m", tiling_placement(cfg, (600.0, 600.0)))
    hover("tiling_best", best["uav_xy"])
    rng = np.random.default_rng(args.seed)
    out, support, reward = env.reset(episode_seeds=seeds), [], []
    while not out.truncated[0]:
        out = env.step(rng.integers(0, env.n_actions, size=(env.batch_size, env.n_uavs)))
        support.append(out.info.support_rate)
        reward.append(out.reward)
    rows["random_walk"] = row(np.mean(support, 0), np.mean(reward, 0))
    strong = with_noise(cfg, "dual", "strong")
    for name, c in (("tiling_best_flown", cfg), ("tiling_best_flown_strong_dual", strong)):
        out = fly_to_targets(c, seeds, best["uav_xy"])
        rows[name] = {**row(out["support_rate"], out["reward"]), "return_per_episode": summary(out["return"])}
    result = {"script": "scripts/placement_ceiling.py",
              "config": str(Path(args.config).resolve().relative_to(ROOT)),
              "episodes": args.episodes, "seed": args.seed,
              "best_tiling": {"offset_xy_m": list(best["offset_xy"]), "uav_xy_m": best["uav_xy"].tolist(),
                              "expected_support_uniform_users": best["expected_support"],
                              "plateau_m": [list(p) for p in best["plateau_m"]]},
              "tiling_offset_sweep_support_rate": sweep, "rows": rows,
              "seconds": round(time.time() - start, 1)}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=2) + "\n")
    for name, row in rows.items():
        print(f"{name:32s} support {row['support_rate']['mean']:.3f} ± {row['support_rate']['sem']:.3f}  "
              f"reward/step {row['reward_per_step']['mean']:.3f}")
    print("sweep", sweep)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
