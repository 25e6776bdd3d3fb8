"""``qmacn-hardware eval``: trained fleets flown greedily with their actors' <O> from hardware backends.

Every backend plays the same episodes (seeds derive_seed(run seed, EVAL_EPISODE, i) and the action
stream derive_seed(run seed, EVAL_ACTION, 1), as the offline evaluation of the trained fleet,
trainer.evaluate_run's eval_trained.npz), so the backends are paired episode by episode. Backends:
``exact`` (the engine as trained), ``shots`` (exact circuit, S shots), the engine's depolarizing,
amplitude damping and readout error at the configured strengths, and each device (transpiled, the
device's calibrated noise, S shots, Aer). Reported per policy and backend: mean support rate and
episode reward with 95 % t-intervals, and the paired loss against ``exact``; across policies, the mean
of the per-policy values with a t-interval over policies.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from qmacn_ros.experiments.aggregate import summarize
from qmacn_ros.experiments.hardware_config import HardwareEvalConfig
from qmacn_ros.experiments.hardware_policies import TrainedFleet
from qmacn_ros.experiments.rollout import evaluate
from qmacn_ros.quantum.devices import AerDevice, EngineBackend, Estimator
from qmacn_ros.quantum.networks import QuantumActor
from qmacn_ros.seeding import EVAL_ACTION, EVAL_EPISODE, derive_seed

METRICS = ("mean_support_rate", "total_reward")
#: at most this many policies get a marker series (with their own CI) in the figure; more: the mean over them
MAX_SERIES = 5


class EstimatedActor(nn.Module):
    """An actor whose <O> come from ``estimator``: logits beta_a * <O> (float32), as QuantumActor's."""

    def __init__(self, actor: QuantumActor, estimator: Estimator) -> None:
        super().__init__()
        self.actor, self.estimator = actor, estimator

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        values = torch.as_tensor(self.estimator.expectations(self.actor, x.detach().numpy()))
        return self.actor.readout(values).to(torch.float32)


def backends(config: HardwareEvalConfig) -> list[Estimator]:
    """The study's backends, in the order of its tables."""
    counts = sorted({*config.shots_sweep, config.shots})   # the exact circuit at each shot count
    out: list[Estimator] = [EngineBackend("exact"), *(EngineBackend(f"shots S={s}", {"shots": s})
                                                      for s in counts)]
    out += [EngineBackend(f"depolarizing p={p:g}", {"depolarizing": p}) for p in config.depolarizing]
    out += [EngineBackend(f"damping gamma={g:g}", {"amplitude_damping": g}) for g in config.amplitude_damping]
    out += [EngineBackend(f"readout r={r:g}", {"readout_error": r}) for r in config.readout_error]
    out += [AerDevice(d, config.shots, config.seed, config.optimization_level, config.idle_noise)
            for d in config.devices]
    return out


@dataclass(frozen=True)
class BackendRun:
    """One policy on one backend: per-episode metrics and the run's CPU time."""

    backend: str
    episodes: dict[str, list[float]]
    cpu_s: float


def evaluate_fleet(fleet: TrainedFleet, estimator: Estimator, config: HardwareEvalConfig) -> BackendRun:
    """``config.episodes`` greedy episodes of ``fleet`` with its actors' <O> from ``estimator``."""
    seeds = [derive_seed(fleet.seed, EVAL_EPISODE, i) for i in range(config.episodes)]
    actors = [EstimatedActor(a, estimator) for a in fleet.actors]
    torch.manual_seed(derive_seed(fleet.seed, EVAL_ACTION, 1, config.seed))  # the engine's shot sampling
    start = time.process_time()
    result = evaluate(fleet.env, actors, seeds, derive_seed(fleet.seed, EVAL_ACTION, 1), config.batch)
    cpu = time.process_time() - start
    return BackendRun(estimator.name, {k: [float(v) for v in result.episodes[k]] for k in METRICS}, cpu)


def _summary(values: Sequence[float]) -> dict:
    s = summarize(values)
    return {"mean": s.mean, "ci95": s.half_width, "n": s.n}


def policy_table(runs: Sequence[BackendRun]) -> list[dict]:
    """Per backend: each metric's mean and CI, and its paired difference to the first run (exact)."""
    exact = runs[0]
    rows = []
    for run in runs:
        row: dict = {"backend": run.backend, "cpu_s": run.cpu_s}
        for k in METRICS:
            ours, ref = np.asarray(run.episodes[k]), np.asarray(exact.episodes[k])
            row[k] = _summary(ours)
            row[f"{k}_loss"] = _summary(ref - ours)  # paired: positive = worse than exact
            row[f"{k}_loss_pct"] = 100 * float((ref - ours).mean() / ref.mean())
        rows.append(row)
    return rows


def across_policies(tables: Sequence[Sequence[dict]]) -> list[dict]:
    """Per backend: the mean over policies of their mean metric and loss, with a t-interval over policies."""
    rows = []
    for i, first in enumerate(tables[0]):
        row: dict = {"backend": first["backend"], "policies": len(tables)}
        for k in (*METRICS, *(f"{m}_loss" for m in METRICS)):
            row[k] = _summary([t[i][k]["mean"] for t in tables])
        rows.append(row)
    return rows


def _fmt(s: dict, digits: int = 3) -> str:
    hw = "" if not np.isfinite(s["ci95"]) else f" ± {s['ci95']:.{digits}f}"
    return f"{s['mean']:.{digits}f}{hw}"


def markdown(result: dict) -> str:
    """The study's tables: one per policy, and one across policies when there are several."""
    lines = [f"Greedy episodes of the ideal env, {result['config']['episodes']} per policy and backend, "
             "paired (the offline evaluation's seeds); mean ± 95 % t-interval half width; loss = exact − "
             "backend (paired per episode), % of exact.", ""]
    head = ("| backend | support rate | support loss | loss % | episode reward | reward loss | loss % | "
            "CPU s |\n|---|---|---|---|---|---|---|---|")
    for policy in result["policies"]:
        lines += [f"**{policy['label']}** (run seed {policy['seed']})", "", head]
        for row in policy["table"]:
            lines.append(
                f"| {row['backend']} | {_fmt(row['mean_support_rate'])} | "
                f"{_fmt(row['mean_support_rate_loss'])} | {row['mean_support_rate_loss_pct']:.1f} | "
                f"{_fmt(row['total_reward'], 2)} | {_fmt(row['total_reward_loss'], 2)} | "
                f"{row['total_reward_loss_pct']:.1f} | {row['cpu_s']:.0f} |")
        lines.append("")
    if len(result["policies"]) > 1:
        lines += ["**Across policies** (mean of the per-policy means ± 95 % t-interval over policies)", "",
                  "| backend | support rate | support loss | episode reward | reward loss |",
                  "|---|---|---|---|---|"]
        for row in result["across"]:
            lines.append(f"| {row['backend']} | {_fmt(row['mean_support_rate'])} | "
                         f"{_fmt(row['mean_support_rate_loss'])} | {_fmt(row['total_reward'], 2)} | "
                         f"{_fmt(row['total_reward_loss'], 2)} |")
        lines.append("")
    return "\n".join(lines)


def figure(result: dict, path: str) -> None:
    """Support loss vs exact per backend (95 % CI): one marker series per policy, or for more than
    MAX_SERIES policies each one's mean and the mean over policies with its CI over them."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [row["backend"] for row in result["policies"][0]["table"]][1:]
    fig, ax = plt.subplots(figsize=(7.5, 0.45 * len(names) + 1.4))
    y = np.arange(len(names))
    count = len(result["policies"])
    for j, policy in enumerate(result["policies"]):
        loss = [r["mean_support_rate_loss"] for r in policy["table"][1:]]
        if count > MAX_SERIES:   # many policies: each one's mean only, the CI is the one over policies
            ax.plot([s["mean"] for s in loss], y + 0.15, "o", ms=3, color="0.65", alpha=0.7,
                    label="per-policy mean" if j == 0 else None)
            continue
        offset = (j - (count - 1) / 2) * 0.8 / max(count, 1)
        ax.errorbar([s["mean"] for s in loss], y + offset, xerr=[np.nan_to_num(s["ci95"]) for s in loss],
                    fmt="o", ms=4, capsize=3, label=f"seed {policy['seed']}")
    if count > MAX_SERIES:
        across = [r["mean_support_rate_loss"] for r in result["across"][1:]]
        ax.errorbar([s["mean"] for s in across], y - 0.15, xerr=[s["ci95"] for s in across], fmt="s",
                    ms=5, capsize=4, color="k", label=f"mean over the {count} policies, 95 % CI over them")
    ax.axvline(0, color="0.6", lw=0.8)
    ax.set_yticks(y, names)
    ax.invert_yaxis()
    ax.set_xlabel("support-rate loss vs exact (exact − backend, paired), 95 % CI")
    ax.set_title("Trained QMACN actors on simulated hardware backends")
    if count > 1:
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


__all__ = ["EstimatedActor", "across_policies", "backends", "evaluate_fleet", "figure", "markdown",
           "policy_table"]
