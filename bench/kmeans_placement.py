"""SciPy's k-means (``placement.kmeans_placement``, ``kmeans2(minit="++")``) against the hand-written
k-means++/Lloyd it replaced (issue 10 item 7), kept below verbatim as the reference.

On the users of the same episodes of a profile (``MobileAccessEnv`` draws them per episode seed, as
``scripts/placement_ceiling.py`` does), both with 8 restarts and at most 100 Lloyd steps: per episode the
inertia (sum of squared user-to-centre distances) and the ``evaluate_placement`` support rate and reward
per step; their means, the paired differences (new - old) with one standard error, how often the two
find the same clustering, and the time. Writes bench/results/kmeans_placement.json.

    python bench/kmeans_placement.py [--episodes 400] [--seed 5]
"""

from __future__ import annotations

import importlib
import json
import sys
import time
from pathlib import Path

import numpy as np

from qmacn_ros.env.placement import evaluate_placement, kmeans_placement

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
ceiling = importlib.import_module("placement_ceiling")   # the ceiling's options, episodes and summaries


def handwritten_kmeans(user_xy: np.ndarray, n_uavs: int, rng: np.random.Generator, *,
                       restarts: int = 8, iterations: int = 100) -> np.ndarray:
    """The package's k-means before SciPy's (qmacn_ros/env/placement.py up to issue 10)."""
    pts = np.asarray(user_xy, dtype=float)
    best, best_inertia = None, np.inf
    for _ in range(restarts):
        centres = [pts[rng.integers(len(pts))]]
        for _ in range(1, n_uavs):
            d2 = ((pts[:, None, :] - np.asarray(centres)[None]) ** 2).sum(-1).min(1)
            total = d2.sum()
            idx = rng.choice(len(pts), p=d2 / total) if total > 0 else rng.integers(len(pts))
            centres.append(pts[idx])
        centres = np.asarray(centres, dtype=float)
        for _ in range(iterations):
            label = ((pts[:, None, :] - centres[None, :, :]) ** 2).sum(-1).argmin(1)
            new = centres.copy()
            for j in range(n_uavs):
                members = pts[label == j]
                if len(members):
                    new[j] = members.mean(0)
            if np.allclose(new, centres):
                break
            centres = new
        inertia = ((pts[:, None, :] - centres[None]) ** 2).sum(-1).min(1).sum()
        if inertia < best_inertia:
            best, best_inertia = centres, inertia
    return best


def inertia(user_xy: np.ndarray, centres: np.ndarray) -> float:
    return float(((user_xy[:, None, :] - centres[None]) ** 2).sum(-1).min(1).sum())


def main(argv: list[str] | None = None) -> int:
    out = ROOT / "bench" / "results" / "kmeans_placement.json"
    args = ceiling.parse_args(argv, __doc__.splitlines()[0], out)
    cfg, _seeds, _env, info = ceiling.episodes(args)
    users = (info.user_xy, info.requested_rate_mbps, info.traffic_class)
    rows, placements = {}, {}
    for name, fn in (("handwritten", handwritten_kmeans), ("scipy", kmeans_placement)):
        rng = np.random.default_rng(args.seed)     # placement_reference's stream
        start = time.process_time()
        xy = np.stack([fn(u, cfg.world.n_uavs, rng) for u in info.user_xy])
        seconds = time.process_time() - start
        out = evaluate_placement(cfg, xy, *users)
        placements[name] = xy
        km2 = np.array([inertia(u, c) for u, c in zip(info.user_xy, xy, strict=True)]) / 1e6
        rows[name] = {"inertia_km2": km2,
                      "support_rate": out["support_rate"], "reward_per_step": out["reward"],
                      "cpu_seconds": seconds}
    old, new = rows["handwritten"], rows["scipy"]
    # the same clustering: the same set of centres (k-means' output order is arbitrary)
    def as_set(xy: np.ndarray) -> np.ndarray:
        return np.sort(xy.view(complex).ravel())

    same = np.array([np.allclose(as_set(a), as_set(b), atol=1e-6)
                     for a, b in zip(placements["handwritten"], placements["scipy"], strict=True)])
    lower = {"scipy": new["inertia_km2"] < old["inertia_km2"] - 1e-9,
             "handwritten": old["inertia_km2"] < new["inertia_km2"] - 1e-9}
    result = {
        "script": "bench/kmeans_placement.py", "config": str(Path(args.config).resolve().relative_to(ROOT)),
        "episodes": args.episodes, "seed": args.seed,
        "rows": {name: {k: round(v, 2) if k == "cpu_seconds" else ceiling.summary(v) for k, v in row.items()}
                 for name, row in rows.items()},
        "paired_new_minus_old": {k: ceiling.summary(new[k] - old[k])
                                 for k in ("inertia_km2", "support_rate", "reward_per_step")},
        "same_clustering_share": float(same.mean()),
        "lower_inertia_share": {k: float(v.mean()) for k, v in lower.items()},
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=2) + "\n")
    for name, row in result["rows"].items():
        print(f"{name:12s} inertia {row['inertia_km2']['mean']:.4f} km2"
              f"  support {row['support_rate']['mean']:.4f} ± {row['support_rate']['sem']:.4f}"
              f"  reward/step {row['reward_per_step']['mean']:.4f}"
              f"  {row['cpu_seconds']} s")
    for k, v in result["paired_new_minus_old"].items():
        print(f"new - old {k:16s} {v['mean']:+.5f} ± {v['sem']:.5f}")
    print(f"same clustering {result['same_clustering_share']:.3f}, "
          f"lower inertia {result['lower_inertia_share']}")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
