"""How training and decentralized inference cost grow with the fleet (M) and the users (N).

On a grid M in {2, 4, 8, 16} x N in {25, 100, 400}, measures side by side in one run (the variants of
one grid point one after the other, so a background load hits them alike):
  qmacn            QMACN, the native kernel (quantum/native), the paper's full-state critic
  qmacn-torch      QMACN on the fused torch engine (kernel: torch; the engine before the native kernel)
  qmacn-summary    QMACN, native kernel, training.critic_input: uav_summary (M (1 + H) critic inputs)
  cmarl            CMARL (parameter-matched MLPs, as in the experiments), full state
  cmarl-summary    CMARL with the summary critic input
and for each:
  update    one update round, joint scheme (1 critic step on |B| = 32 states of dim 2MN + M actor steps)
  infer     one decentralized inference step per agent (actor forward on its own o_m, dim M + 3)
each the fastest of --repeats calls after a warm-up, as thread CPU time (what the call computes; robust
to a loaded machine) and as wall time. Fits log-log slopes of the cost against |S| = 2MN (update; over
the whole grid and over its large states |S| >= 3200) and |O| = M + 3 (infer), to set against section
5-C, and records the critic circuit's blocks, depth and two-qubit gates (quantum/qasm.py circuit_stats).
Prints a table, writes bench/results/scaling.json and bench/results/scaling.png.

    python bench/scaling.py [--repeats 3] [--variants qmacn,qmacn-torch,...]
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
from qmacn_ros.quantum import QuantumCritic
from qmacn_ros.quantum.qasm import circuit_stats
from qmacn_ros.schema import replace

FLEETS = (2, 4, 8, 16)
USERS = (25, 100, 400)
#: variant -> (algorithm, kernel, critic input)
VARIANTS = {
    "qmacn": ("qmacn", "native", "full"),
    "qmacn-torch": ("qmacn", "torch", "full"),
    "qmacn-summary": ("qmacn", "native", "uav_summary"),
    "cmarl": ("cmarl", "native", "full"),
    "cmarl-summary": ("cmarl", "native", "uav_summary"),
}
LARGE_STATE = 3200
GOAL_EXPONENT, GOAL_LARGEST_S = 1.05, 1.0


def timed(fn, repeats: int) -> tuple[float, float]:
    """(thread CPU, wall) seconds: the fastest of ``repeats`` calls after one warm-up call."""
    fn()
    cpu = wall = float("inf")
    for _ in range(repeats):
        c0, w0 = time.thread_time(), time.perf_counter()
        fn()
        cpu, wall = min(cpu, time.thread_time() - c0), min(wall, time.perf_counter() - w0)
    return cpu, wall


def variant_project(project, variant: str):
    _, kernel, critic_input = VARIANTS[variant]
    return dataclasses.replace(
        project,
        actor=replace(project.actor, "actor", kernel=kernel),
        critic=replace(project.critic, "critic", kernel=kernel),
        training=replace(project.training, "training", update_scheme="joint", reward_scale=1.0,
                         critic_input=critic_input),
    )


def measure(project, variant: str, m: int, n: int, repeats: int) -> dict:
    algo = VARIANTS[variant][0]
    project = variant_project(project, variant)
    sizes = NetworkSizes(m, 2 + m + 1, 2 * m * n, 5)
    training = project.training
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

    update_cpu, update_wall = timed(lambda: learner.update(batch), repeats)
    infer_cpu, infer_wall = timed(infer, repeats)
    inner = getattr(critic, "critic", critic)
    return {
        "variant": variant, "algo": algo, "kernel": VARIANTS[variant][1],
        "critic_input": training.critic_input, "M": m, "N": n,
        "state_dim": sizes.state_dim, "obs_dim": sizes.obs_dim,
        "critic_input_dim": inner.input_dim,
        "actor_params": actors[0].num_parameters(), "critic_params": critic.num_parameters(),
        "critic_circuit": circuit_stats(inner) if isinstance(inner, QuantumCritic) else None,
        "update_cpu_s": update_cpu, "update_s": update_wall, "infer_cpu_s": infer_cpu, "infer_s": infer_wall,
    }


def slope(x: list[float], y: list[float]) -> float:
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


def fits(rows: list[dict], variant: str) -> dict:
    r = [x for x in rows if x["variant"] == variant]
    large = [x for x in r if x["state_dim"] >= LARGE_STATE]
    out = {}
    for clock in ("cpu_s", "s"):
        key = f"update_{clock}"
        out[f"update_vs_state_dim_{clock}"] = slope([x["state_dim"] for x in r], [x[key] for x in r])
        out[f"update_vs_state_dim_large_{clock}"] = slope([x["state_dim"] for x in large],
                                                          [x[key] for x in large])
        out[f"infer_vs_obs_dim_{clock}"] = slope([x["obs_dim"] for x in r], [x[f"infer_{clock}"] for x in r])
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--config", default="config/default.yaml")
    ap.add_argument("--repeats", type=int, default=3, help="timed calls per measurement (after one warm-up)")
    ap.add_argument("--variants", default=",".join(VARIANTS), help=f"comma-separated: {', '.join(VARIANTS)}")
    ap.add_argument("--out", default="bench/results/scaling.json")
    args = ap.parse_args()
    variants = args.variants.split(",")
    unknown = sorted(set(variants) - set(VARIANTS))
    if unknown:
        ap.error(f"--variants: unknown {unknown}")
    torch.set_num_threads(1)
    project = load_config(args.config)
    project = dataclasses.replace(project, training=replace(project.training, "training", classical_hidden=0))
    rows = []
    print(f"{'M':>3} {'N':>4} {'|S|':>6} | " + " ".join(f"{v + ' ms':>20}" for v in variants)
          + "   (update, thread CPU / wall)", flush=True)
    for m in FLEETS:
        for n in USERS:
            point = [measure(project, v, m, n, args.repeats) for v in variants]
            rows += point
            cells = " ".join(f"{p['update_cpu_s'] * 1e3:9.1f}/{p['update_s'] * 1e3:9.1f} " for p in point)
            print(f"{m:>3} {n:>4} {2 * m * n:>6} | {cells}", flush=True)
    fitted = {v: fits(rows, v) for v in variants}
    for v, f in fitted.items():
        print(f"{v}: update vs |S| slope {f['update_vs_state_dim_cpu_s']:.2f} CPU / "
              f"{f['update_vs_state_dim_s']:.2f} wall (|S| >= {LARGE_STATE}: "
              f"{f['update_vs_state_dim_large_cpu_s']:.2f} / {f['update_vs_state_dim_large_s']:.2f}); "
              f"inference vs |O| {f['infer_vs_obs_dim_cpu_s']:.2f} CPU")
    ratios = {}
    if "qmacn" in variants:
        base = {(x["M"], x["N"]): x for x in rows if x["variant"] == "qmacn"}
        for v in variants:
            if v != "qmacn":
                ratios[f"{v}/qmacn"] = {
                    f"{x['M']}x{x['N']}": x["update_cpu_s"] / base[x["M"], x["N"]]["update_cpu_s"]
                    for x in rows if x["variant"] == v}
    largest = {x["variant"]: x for x in rows if (x["M"], x["N"]) == (FLEETS[-1], USERS[-1])}
    goals = {v: {"exponent_cpu": fitted[v]["update_vs_state_dim_cpu_s"] <= GOAL_EXPONENT,
                 "exponent_wall": fitted[v]["update_vs_state_dim_s"] <= GOAL_EXPONENT,
                 "largest_update_cpu": largest[v]["update_cpu_s"] <= GOAL_LARGEST_S,
                 "largest_update_wall": largest[v]["update_s"] <= GOAL_LARGEST_S}
             for v in variants if v.startswith("qmacn")}
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    goal_text = f"exponent <= {GOAL_EXPONENT}, M={FLEETS[-1]} N={USERS[-1]} update <= {GOAL_LARGEST_S} s"
    meta = {"repeats": args.repeats, "clock": "update_cpu_s: thread CPU time; update_s: wall time",
            "goals": goal_text}
    out.write_text(json.dumps({"meta": meta, "rows": rows, "fits": fitted, "ratios_update_cpu": ratios,
                               "goals_met": goals}, indent=2))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for v, marker in zip(variants, "osd^v", strict=False):
        r = [x for x in rows if x["variant"] == v]
        axes[0].loglog([x["state_dim"] for x in r], [x["update_cpu_s"] * 1e3 for x in r], marker, label=v)
        axes[1].loglog([x["obs_dim"] for x in r], [x["infer_cpu_s"] * 1e6 for x in r], marker, label=v)
    axes[0].set(xlabel="|S| = 2MN", ylabel="one update round [ms CPU]", title="training step (joint scheme)")
    axes[1].set(xlabel="|O| = M + 3", ylabel="one actor decision [us CPU]", title="decentralized inference")
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
        ax.legend()
    fig.tight_layout()
    fig.savefig(out.with_suffix(".png"), dpi=110)


if __name__ == "__main__":
    main()
