"""How training and decentralized inference cost grow with the fleet (M) and the users (N).

For QMACN and CMARL (parameter-matched, as in the experiments), on a grid M in {2, 4, 8, 16} x
N in {25, 100, 400}, measures side by side in one run:
  update    one update round, joint scheme (1 critic step on |B| = 32 states of dim 2MN + M actor steps)
  infer     one decentralized inference step per agent (actor forward on its own o_m, dim M + 3)
and fits log-log slopes of the cost against |S| = 2MN (update) and |O| = M + 3 (infer), to set against
section 5-C (C_QA = Omega(|O| + |theta| + |A|), C_CA = Omega(|O| |theta| |A|)). Prints a table, writes
bench/results/scaling.json and bench/results/scaling.png.

    python bench/scaling.py [--seconds 0.3]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import numpy as np
import torch

from qmacn_ros.interface.profile import load_config
from qmacn_ros.learning import Batch, CTDELearner, NetworkSizes, build_networks
from qmacn_ros.schema import replace

FLEETS = (2, 4, 8, 16)
USERS = (25, 100, 400)


def timed(fn, seconds: float) -> float:
    """Fastest of the calls made in about ``seconds`` after a warm-up (robust to a shared machine)."""
    fn()
    best, start = float("inf"), time.perf_counter()
    while True:
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
        if time.perf_counter() - start >= seconds:
            return best


def measure(project, algo: str, m: int, n: int, seconds: float) -> dict:
    sizes = NetworkSizes(m, 2 + m + 1, 2 * m * n, 5)
    training = replace(project.training, "training", update_scheme="joint")
    actors, critic = build_networks(algo, project.actor, project.critic, training, sizes, seed=0)
    learner = CTDELearner(actors, critic, training)
    g = torch.Generator().manual_seed(0)
    b = training.batch_size
    batch = Batch(
        torch.rand(b, sizes.state_dim, generator=g),
        torch.rand(b, m, sizes.obs_dim, generator=g),
        torch.randint(0, 5, (b, m), generator=g),
        torch.rand(b, generator=g),
        torch.rand(b, sizes.state_dim, generator=g),
        torch.rand(b, m, sizes.obs_dim, generator=g),
        torch.zeros(b, dtype=torch.bool),
    )
    obs = torch.rand(1, sizes.obs_dim, generator=g)

    def infer():
        with torch.no_grad():
            actors[0](obs).argmax()

    return {
        "algo": algo,
        "M": m,
        "N": n,
        "state_dim": sizes.state_dim,
        "obs_dim": sizes.obs_dim,
        "actor_params": actors[0].num_parameters(),
        "critic_params": critic.num_parameters(),
        "update_s": timed(lambda: learner.update(batch), seconds),
        "infer_s": timed(infer, seconds),
    }


def slope(x: list[float], y: list[float]) -> float:
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--config", default="config/default.yaml")
    ap.add_argument("--seconds", type=float, default=0.3, help="time budget per measurement")
    ap.add_argument("--out", default="bench/results/scaling.json")
    args = ap.parse_args()
    torch.set_num_threads(1)
    project = load_config(args.config)
    project = dataclasses.replace(project, training=replace(project.training, "training", classical_hidden=0))
    rows = [
        measure(project, algo, m, n, args.seconds)
        for m in FLEETS
        for n in USERS
        for algo in ("qmacn", "cmarl")
    ]
    print(
        f"{'M':>3} {'N':>4} {'|S|':>6} {'|O|':>4} | {'QMACN upd ms':>12} {'CMARL upd ms':>12} {'ratio':>6} | "
        f"{'QMACN inf us':>12} {'CMARL inf us':>12} {'ratio':>6} | params q/c critic"
    )
    for q, c in zip(rows[0::2], rows[1::2], strict=True):
        print(
            f"{q['M']:>3} {q['N']:>4} {q['state_dim']:>6} {q['obs_dim']:>4} | {q['update_s'] * 1e3:12.2f} "
            f"{c['update_s'] * 1e3:12.2f} {q['update_s'] / c['update_s']:6.1f} | {q['infer_s'] * 1e6:12.1f} "
            f"{c['infer_s'] * 1e6:12.1f} {q['infer_s'] / c['infer_s']:6.1f} | "
            f"{q['critic_params']}/{c['critic_params']}"
        )
    fits = {}
    for algo in ("qmacn", "cmarl"):
        r = [x for x in rows if x["algo"] == algo]
        fits[algo] = {
            "update_vs_state_dim": slope([x["state_dim"] for x in r], [x["update_s"] for x in r]),
            "infer_vs_obs_dim": slope([x["obs_dim"] for x in r], [x["infer_s"] for x in r]),
        }
        print(
            f"{algo}: log-log slope update vs |S| = {fits[algo]['update_vs_state_dim']:.2f}, "
            f"inference vs |O| = {fits[algo]['infer_vs_obs_dim']:.2f}"
        )
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"rows": rows, "fits": fits}, indent=2))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for algo, marker in (("qmacn", "o"), ("cmarl", "s")):
        r = [x for x in rows if x["algo"] == algo]
        axes[0].loglog([x["state_dim"] for x in r], [x["update_s"] * 1e3 for x in r], marker, label=algo)
        axes[1].loglog([x["obs_dim"] for x in r], [x["infer_s"] * 1e6 for x in r], marker, label=algo)
    axes[0].set(xlabel="|S| = 2MN", ylabel="one update round [ms]", title="training step (joint scheme)")
    axes[1].set(xlabel="|O| = M + 3", ylabel="one actor decision [us]", title="decentralized inference")
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
        ax.legend()
    fig.tight_layout()
    fig.savefig(out.with_suffix(".png"), dpi=110)


if __name__ == "__main__":
    main()
