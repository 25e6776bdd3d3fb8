"""Figures (PNG) and DIR/results.md of an experiment folder (paper section 6).

Relative performance is (ours - reference) / |reference| * 100 on seed means of the final values
(the last ``experiment.final_fraction`` of the training episodes), as the paper's Tables training and
inference report them. Each claim is a comparison of two runs (``aggregate.compare``: paired on the
seeds they share, which share their episodes; paired t and Wilcoxon signed-rank, else Welch and
Mann-Whitney), with 95 % CIs of the effect sizes; the claims of the table are Holm-corrected together
and get one verdict each: holds / does not hold / undetermined (docs/training.md "Statistics").
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from qmacn_ros.env import MobileAccessEnv
from qmacn_ros.env.placement import placement_reference
from qmacn_ros.experiments.aggregate import (
    ALPHA,
    Comparison,
    Results,
    Summary,
    band,
    compare,
    holm_verdicts,
    moving_average,
    summarize,
)
from qmacn_ros.experiments.controls import ceiling_rows, ingredient_claims
from qmacn_ros.experiments.noise_figure import noise_figure
from qmacn_ros.experiments.plan import hidden_name, lr_name
from qmacn_ros.experiments.prestated import ClaimsConfig
from qmacn_ros.experiments.prestated import evaluate as evaluate_claims
from qmacn_ros.experiments.prestated_report import CLAIMS_JSON
from qmacn_ros.experiments.prestated_report import section as claims_section
from qmacn_ros.experiments.prestated_report import to_json as claims_json
from qmacn_ros.experiments.runs import EVAL_EPISODE, RunSpec, derive_seed
from qmacn_ros.interface.benchmarks import (
    BENCHMARKS,
    CONTROL_BENCHMARKS,
    LABELS,
    MAIN_BENCHMARKS,
    STRONG_BENCHMARKS,
)
from qmacn_ros.interface.profile import ProjectConfig

#: the report's claims tables as data, beside results.md (read by the findings table, qmacn-results)
REPORT_JSON = "report.json"

# The paper's Tables training and inference (unit %) and section 6-E (energy).
PAPER_TABLE_TRAINING = {
    "qmacn": (21.27, 27.44, 6.390),
    "qmacn_state": (15.98, 24.22, 4.513),
    "qmacn_action": (19.36, 23.83, 5.460),
    "qmacn_dual": (8.150, 15.28, 2.566),
}
PAPER_TABLE_INFERENCE = {
    "qmacn_dual": (46.96, 28.75),
    "qmacn_state": (36.12, 19.41),
    "qmacn_action": (35.87, 19.47),
}
PAPER_ENERGY = (11.8, 47.8)
TRAIN_COLUMNS = (
    ("total_reward", "Total reward"),
    ("mean_support_rate", "Average support rate"),
    ("mean_total_qos", "Average total QoS"),
)
QMACN_VARIANTS = ("qmacn", "qmacn_state", "qmacn_action", "qmacn_dual")


def relative(a: float, b: float) -> float:
    return math.nan if not b or math.isnan(a) or math.isnan(b) else (a - b) / abs(b) * 100.0


def verdict(a: Summary, b: Summary) -> str:
    """Whether a > b over seeds (Welch), one claim alone: a plain word and the evidence. Tables use
    :func:`claims_table` (paired where possible, Holm-corrected)."""
    if a.n == 0 or b.n == 0:
        return "not measured"
    diff = a.mean - b.mean
    if a.n < 2 or b.n < 2:
        return f"{'holds' if diff > 0 else 'does not hold'} in the mean ({min(a.n, b.n)} seed, no test)"
    p = compare(summarize(a.values), summarize(b.values)).p_t   # Welch; NaN for zero variance
    if not math.isfinite(p) or not math.isfinite(diff):   # zero variance or NaN values: no evidence
        return "undetermined (the test is undefined: p is NaN)"
    if diff > 0:
        return (
            f"holds (Welch p = {p:.3g})" if p < 0.05 else f"holds in the mean, not significant (p = {p:.3g})"
        )
    return f"does not hold, reversed (p = {p:.3g})" if p < 0.05 else f"does not hold (p = {p:.3g})"


def fmt(s: Summary, digits: int = 3) -> str:
    if s.n == 0:
        return "n/a"
    return f"{s.mean:.{digits}g}" + ("" if math.isnan(s.half_width) else f" ± {s.half_width:.2g}")


def pct(x: float) -> str:
    return "n/a" if math.isnan(x) else f"{x:+.2f} %"


def _num(x: float, digits: int = 3) -> str:
    return "n/a" if not math.isfinite(x) else f"{x:.{digits}g}"


def _ci(ci: tuple[float, float], digits: int = 3, unit: str = "") -> str:
    lo, hi = ci
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return ""
    return f" [{lo:.{digits}g}, {hi:.{digits}g}]{unit}"


def claim_row(claim: str, c: Comparison) -> str:
    """One row of the claims table (columns of :data:`CLAIM_HEADER`)."""
    if c.n_a == 0 or c.n_b == 0:
        return f"| {claim} | undetermined (not measured) | | | | | | | |"
    n = f"{c.n_pairs} pairs" if c.paired else f"{c.n_a} vs {c.n_b} seeds"
    rel = "n/a" if not math.isfinite(c.rel_pct) else f"{c.rel_pct:+.1f} %" + _ci(c.rel_ci, 3, " %")
    return (f"| {claim} | **{c.verdict}** | {_num(c.mean_a)} vs {_num(c.mean_b)} | "
            f"{_num(c.diff)}{_ci(c.diff_ci)} | {rel} | {_num(c.std_effect)}{_ci(c.std_ci, 2)} | "
            f"{c.test}, {n} | {_num(c.p_t)} / {_num(c.p_holm)} | {_num(c.p_rank)} |")


CLAIM_HEADER = [
    "| claim (a > b) | verdict | a vs b | a − b [95 % CI] | relative [95 % CI] | d [95 % CI] | test, n | "
    "p / p Holm | p rank test |",
    "|---|---|---|---|---|---|---|---|---|",
]


Claims = list[tuple[str, Summary, Summary]]


def decided_claims(claims: Claims, alpha: float = ALPHA) -> list[tuple[str, Comparison]]:
    """Every claim "a > b" compared, Holm-corrected over the table, one verdict each."""
    comparisons = holm_verdicts([compare(a, b) for _, a, b in claims], alpha)
    return [(text, c) for (text, _, _), c in zip(claims, comparisons, strict=True)]


def claims_table(claims: Claims, alpha: float = ALPHA) -> list[str]:
    """Markdown rows of :func:`decided_claims`."""
    return [*CLAIM_HEADER, *(claim_row(text, c) for text, c in decided_claims(claims, alpha))]


def _finite_or_none(x: Any) -> Any:
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, (tuple, list)):
        return [_finite_or_none(v) for v in x]
    return x


def claims_record(claims: Claims, alpha: float = ALPHA) -> list[dict[str, Any]]:
    """The rows of :func:`claims_table` as plain data (report.json; NaN as null)."""
    return [{"claim": text, **{k: _finite_or_none(v) for k, v in dataclasses.asdict(c).items()}}
            for text, c in decided_claims(claims, alpha)]


def _plot_curves(
    ax, results: Results, names: list[str], column: str, window: int, labels: dict[str, str]
) -> None:
    for name in names:
        runs = results.metrics.get(name)
        if not runs:
            continue
        mean, lo, hi = band([moving_average(m[column], window) for m in runs])
        x = np.arange(1, len(mean) + 1)
        (line,) = ax.plot(x, mean, label=f"{labels.get(name, name)} (n={len(runs)})", lw=1.2)
        ax.fill_between(x, lo, hi, color=line.get_color(), alpha=0.2, lw=0)
    ax.set_xlabel("training episode")
    ax.grid(alpha=0.3)


STATIC_LABELS = {
    "kmeans": "static k-means placement (knows the users: an oracle)",
    "tiling": "best user-blind tiling (the ceiling for actors that never see the users)",
}


def static_reference(project: ProjectConfig) -> dict[str, dict[str, float]]:
    """Static placements hovering all episode (ideal env, the evaluation episodes): k-means with full
    knowledge of the users, and the best user-blind tiling (``placement.best_tiling``)."""
    ex = project.experiment
    seeds = [derive_seed(ex.seed_base, EVAL_EPISODE, i) for i in range(ex.inference_episodes)]
    steps = MobileAccessEnv(project.env, batch_size=1).steps_per_episode
    out = {}
    for method in STATIC_LABELS:
        ref = placement_reference(project.env, seeds, method, seed=ex.seed_base)
        out[method] = {
            "total_reward": float(ref["reward"].mean() * steps),
            "mean_support_rate": float(ref["support_rate"].mean()),
            "mean_total_qos": float(ref["total_qos"].mean()),
        }
    return out


def make_figures(
    project: ProjectConfig, results: Results, root: Path, static: dict[str, dict[str, float]] | None
) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ex, w = project.experiment, project.experiment.smoothing
    figdir = root / "figures"
    figdir.mkdir(parents=True, exist_ok=True)
    written = []

    def save(fig: plt.Figure, name: str) -> None:
        fig.tight_layout()
        fig.savefig(figdir / name, dpi=110)
        plt.close(fig)
        written.append(f"figures/{name}")

    groups = (  # the paper's benchmarks, then the strong-regime ones and the controls next to QMACN and CMARL
        ("training.png", "Training (Fig. overall_result)",
         [b for b in ex.benchmarks if b in MAIN_BENCHMARKS]),
        ("training_strong.png", "Training in the strong noise regime",
         [b for b in ("qmacn", *STRONG_BENCHMARKS) if b in ex.benchmarks]),
        ("training_controls.png", "Training of the controls",
         [b for b in ("qmacn", "cmarl", *CONTROL_BENCHMARKS) if b in ex.benchmarks]),
    )
    for name, title, bench in groups:
        bench = [b for b in bench if b in results.metrics]
        if not bench or (name != "training.png" and len(bench) <= 2):
            continue
        fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
        for ax, (col, col_title) in zip(axes, TRAIN_COLUMNS, strict=True):
            _plot_curves(ax, results, bench, col, w, LABELS)
            for (method, ref), style in zip((static or {}).items(), ("--", ":"), strict=False):
                ax.axhline(ref[col], color="k", ls=style, lw=1, label=STATIC_LABELS[method])
            ax.set_title(col_title)
        axes[0].legend(fontsize=7)
        fig.suptitle(f"{title}, moving average over {w} episodes, 95 % band over seeds")
        save(fig, name)
    save(noise_figure(project.env, ex.seed_base), "noise.png")
    sweep = [hidden_name(h) for h in ex.hidden_sweep if hidden_name(h) in results.metrics]
    if sweep:
        fig, ax = plt.subplots(figsize=(7, 4.2))
        labels = {hidden_name(h): f"CMARL dim={h}" for h in ex.hidden_sweep} | LABELS
        _plot_curves(ax, results, [*sweep, "qmacn", "random"], "total_reward", w, labels)
        ax.set_title("Hidden-size sweep, ideal env (Fig. with_classical_NN)")
        ax.set_ylabel("total reward")
        ax.legend(fontsize=7)
        save(fig, "hidden_sweep.png")
    lrs = [lr_name(x) for x in ex.learning_rates if lr_name(x) in results.metrics]
    if lrs:
        fig, ax = plt.subplots(figsize=(7, 4.2))
        labels = {lr_name(x): f"lr = {x:g}" for x in ex.learning_rates}
        labels["qmacn"] = f"lr = {project.training.lr_actor:g}"
        _plot_curves(ax, results, ["qmacn", *lrs], "total_reward", w, labels)
        ax.set_title("Actor learning rate, QMACN ideal (Fig. lr)")
        ax.set_ylabel("total reward")
        ax.legend(fontsize=7)
        save(fig, "lr_study.png")
    variants = [v for v in (*QMACN_VARIANTS, "cmarl", "random") if results.evals.get(v, {}).get("noisy")]
    if variants:
        fig, axes = plt.subplots(2, 2, figsize=(11, 8))
        # key: the per-step curve; mean_<key>: its episode metric
        for col, key, title in ((0, "support_rate", "Support rate"), (1, "total_qos", "Total QoS")):
            ax = axes[0, col]
            for v in variants:
                mean, lo, hi = band([e.curves[key] for e in results.evals[v]["noisy"]])
                x = np.arange(1, len(mean) + 1)
                (line,) = ax.plot(x, mean, label=LABELS[v], lw=1.2)
                ax.fill_between(x, lo, hi, color=line.get_color(), alpha=0.2, lw=0)
            ax.set_title(f"{title} per step, {ex.inference_noise}-noise env")
            ax.set_xlabel("time step")
            ax.grid(alpha=0.3)
            ax = axes[1, col]
            sums = [results.eval_value(v, "noisy", f"mean_{key}") for v in variants]
            ax.bar(
                range(len(variants)),
                [s.mean for s in sums],
                yerr=[0 if math.isnan(s.half_width) else s.half_width for s in sums],
                capsize=4,
            )
            ax.set_xticks(
                range(len(variants)), [LABELS[v] for v in variants], rotation=25, ha="right", fontsize=7
            )
            ax.set_title(f"Average {title.lower()} ({ex.inference_episodes} episodes per seed)")
        axes[0, 0].legend(fontsize=7)
        fig.suptitle("Inference in the noisy environment (Fig. inference)")
        save(fig, "inference.png")
    ev = results.evals.get("qmacn", {})
    if ev.get("trained") and ev.get("untrained"):
        fig, axes = plt.subplots(1, 3, figsize=(14, 4))
        for label, style in (("untrained", "--"), ("trained", "-")):
            mean, lo, hi = band([e.curves["energy_total_j"] / 1e3 for e in ev[label]])
            x = np.arange(1, len(mean) + 1)
            axes[0].plot(x, mean, style, label=label)
            axes[0].fill_between(x, lo, hi, alpha=0.2, lw=0)
        axes[0].set_title("Total residual energy of the fleet [kJ]")
        axes[0].set_xlabel("time step")
        axes[0].legend()
        for ax, key, title in (
            (axes[1], "mean_residual_j", "Average residual per UAV [kJ]"),
            (axes[2], "mean_final_residual_j", "Final residual per UAV [kJ]"),
        ):
            sums = [results.eval_value("qmacn", lab, key) for lab in ("untrained", "trained")]
            ax.bar(
                [0, 1],
                [s.mean / 1e3 for s in sums],
                yerr=[0 if math.isnan(s.half_width) else s.half_width / 1e3 for s in sums],
                capsize=4,
            )
            ax.set_xticks([0, 1], ["untrained", "trained"])
            ax.set_title(title)
        fig.suptitle("QMACN fleet energy before/after training, ideal env (Fig. energy)")
        save(fig, "energy.png")
    return written


def write_report(project: ProjectConfig, specs: list[RunSpec], root: Path,
                 prestated: ClaimsConfig | None = None) -> Path:
    """Figures and ``root/results.md`` from whatever runs of ``specs`` have finished; with ``prestated``
    (an experiment's pre-stated claims, claims.yaml) also their section and ``root/claims.json``."""
    results = Results(Path(root), specs)
    ex, frac = project.experiment, project.experiment.final_fraction
    static = static_reference(project) if ex.static_placement else None
    figures = make_figures(project, results, Path(root), static)
    lines = [
        "# Results",
        "",
        f"Profile: {ex.episodes} episodes per run, {ex.seeds} seed(s) planned, "
        f"{project.env.steps_per_episode} steps per episode. Final values: mean of the last "
        f"{frac:.0%} of the training episodes per seed, then mean ± 95 % t-interval over seeds.",
        "",
        "## Runs finished",
        "",
        "| run | seeds | actor params | critic params | architecture |",
        "|---|---|---|---|---|",
    ]
    for name in results.names():
        s = results.summaries[name][0]
        p = s.get("parameters", {})
        arch = " / ".join(s.get("architecture", [])) or "-"
        lines.append(
            f"| {name} | {len(results.summaries[name])} | {p.get('actor', '-')} | "
            f"{p.get('critic', '-')} | {arch} |"
        )
    lines += [
        "",
        "## Final training values",
        "",
        "| run | total reward | support rate | total QoS |",
        "|---|---|---|---|",
    ]
    for name in results.names():
        cells = [fmt(results.final(name, c, frac)) for c, _ in TRAIN_COLUMNS]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    for method, ref in (static or {}).items():
        lines.append(
            f"| {STATIC_LABELS[method]}, reference, not trained | {ref['total_reward']:.3g} | "
            f"{ref['mean_support_rate']:.3g} | {ref['mean_total_qos']:.3g} |"
        )
    lines += [
        "",
        "## Table training: relative performance over CMARL (%)",
        "",
        "| benchmark | reward (ours) | reward (paper) | support (ours) | support (paper) | "
        "QoS (ours) | QoS (paper) |",
        "|---|---|---|---|---|---|---|",
    ]
    for v in QMACN_VARIANTS:
        ours = [
            relative(results.final(v, c, frac).mean, results.final("cmarl", c, frac).mean)
            for c, _ in TRAIN_COLUMNS
        ]
        paper = PAPER_TABLE_TRAINING[v]
        lines.append(
            f"| {LABELS[v]} | "
            + " | ".join(f"{pct(o)} | {p:+.2f} %" for o, p in zip(ours, paper, strict=True))
            + " |"
        )
    lines += [
        "",
        f"## Table inference: noise-trained over ideal QMACN in the {ex.inference_noise}-noise env (%)",
        "",
        "| benchmark | avg support (ours) | (paper) | avg QoS (ours) | (paper) | support abs. | QoS abs. |",
        "|---|---|---|---|---|---|---|",
    ]
    base_sr = results.eval_value("qmacn", "noisy", "mean_support_rate")
    base_q = results.eval_value("qmacn", "noisy", "mean_total_qos")
    for v in ("qmacn_dual", "qmacn_state", "qmacn_action"):
        sr = results.eval_value(v, "noisy", "mean_support_rate")
        q = results.eval_value(v, "noisy", "mean_total_qos")
        ps, pq = PAPER_TABLE_INFERENCE[v]
        lines.append(
            f"| {LABELS[v]} | {pct(relative(sr.mean, base_sr.mean))} | {ps:+.2f} % | "
            f"{pct(relative(q.mean, base_q.mean))} | {pq:+.2f} % | {fmt(sr)} | {fmt(q)} |"
        )
    lines.append(f"| {LABELS['qmacn']} (reference) | | | | | {fmt(base_sr)} | {fmt(base_q)} |")
    strong_runs = [n for n in results.names() if results.evals.get(n, {}).get("noisy_strong")]
    strong_base_sr = results.eval_value("qmacn", "noisy_strong", "mean_support_rate")
    if strong_runs:
        lines += [
            "",
            "## Table inference, strong noise regime: every run in the strong dual-noise env (%)",
            "",
            "| run | avg support over ideal QMACN | avg QoS over ideal QMACN | support abs. | QoS abs. |",
            "|---|---|---|---|---|",
        ]
        strong_base_q = results.eval_value("qmacn", "noisy_strong", "mean_total_qos")
        for v in strong_runs:
            sr = results.eval_value(v, "noisy_strong", "mean_support_rate")
            q = results.eval_value(v, "noisy_strong", "mean_total_qos")
            lines.append(f"| {LABELS.get(v, v)} | {pct(relative(sr.mean, strong_base_sr.mean))} | "
                         f"{pct(relative(q.mean, strong_base_q.mean))} | {fmt(sr)} | {fmt(q)} |")
    tr_avg = results.eval_value("qmacn", "trained", "mean_residual_j")
    un_avg = results.eval_value("qmacn", "untrained", "mean_residual_j")
    tr_fin = results.eval_value("qmacn", "trained", "mean_final_residual_j")
    un_fin = results.eval_value("qmacn", "untrained", "mean_final_residual_j")
    lines += [
        "",
        "## Energy: trained vs untrained QMACN fleet (ideal env)",
        "",
        "| | untrained [J] | trained [J] | ours | paper |",
        "|---|---|---|---|---|",
        f"| average residual per UAV | {fmt(un_avg, 6)} | {fmt(tr_avg, 6)} | "
        f"{pct(relative(tr_avg.mean, un_avg.mean))} | +{PAPER_ENERGY[0]} % |",
        f"| final residual per UAV | {fmt(un_fin, 6)} | {fmt(tr_fin, 6)} | "
        f"{pct(relative(tr_fin.mean, un_fin.mean))} | +{PAPER_ENERGY[1]} % |",
    ]
    R = results.final
    reward = "total_reward"
    claims: list[tuple[str, Summary, Summary]] = [
        ("QMACN (ideal) reaches a higher final total reward than CMARL", R("qmacn", reward, frac),
         R("cmarl", reward, frac)),
        ("QMACN (ideal) beats the random walk in final total reward", R("qmacn", reward, frac),
         R("random", reward, frac)),
        ("CMARL beats the random walk in final total reward", R("cmarl", reward, frac),
         R("random", reward, frac)),
    ]
    for v in QMACN_VARIANTS[1:]:
        claims.append((f"{LABELS[v]} beats CMARL in final total reward", R(v, reward, frac),
                       R("cmarl", reward, frac)))
    for a, b in zip(("qmacn", "qmacn_action", "qmacn_state"), ("qmacn_action", "qmacn_state", "qmacn_dual"),
                    strict=True):
        claims.append((f"final reward order: {LABELS[a]} > {LABELS[b]}", R(a, reward, frac),
                       R(b, reward, frac)))
    for v in ("qmacn_dual", "qmacn_state", "qmacn_action"):
        claims.append((f"in the noisy env, {LABELS[v]} serves more users than ideal QMACN",
                       results.eval_value(v, "noisy", "mean_support_rate"), base_sr))
    for v in ("qmacn_state", "qmacn_action"):
        claims.append((f"in the noisy env, QMACN w/ dual noise serves more users than {LABELS[v]}",
                       results.eval_value("qmacn_dual", "noisy", "mean_support_rate"),
                       results.eval_value(v, "noisy", "mean_support_rate")))
    noise_trained = [n for n in strong_runs if n in BENCHMARKS and BENCHMARKS[n].algo == "qmacn"
                     and BENCHMARKS[n].noise != "none"]   # not the controls, which train in the ideal env
    for v in noise_trained:
        claims.append((f"in the strong dual-noise env, {LABELS.get(v, v)} serves more users than ideal QMACN",
                       results.eval_value(v, "noisy_strong", "mean_support_rate"), strong_base_sr))
    claims.append(("trained fleets keep more energy than untrained ones (average residual)", tr_avg, un_avg))
    claims.append(("trained fleets keep more energy than untrained ones (final residual)", tr_fin, un_fin))
    base_lr = R("qmacn", reward, frac)
    for x in ex.learning_rates:
        if lr_name(x) in results.metrics:
            claims.append((f"lr {project.training.lr_actor:g} beats lr {x:g} (final reward)", base_lr,
                           R(lr_name(x), reward, frac)))
    sweep = {h: R(hidden_name(h), reward, frac) for h in ex.hidden_sweep if hidden_name(h) in results.metrics}
    for h, summary in sweep.items():
        claims.append((f"QMACN beats CMARL of hidden width {h} (final reward)", base_lr, summary))
    lines += [
        "",
        "## The paper's claims on our environment",
        "",
        f"Each claim \"a > b\" is tested on the seeds both runs have (paired: they share their training "
        f"and evaluation episodes), else unpaired. Verdict from the two-sided t-test after Holm's correction "
        f"over the {len(claims)} claims of this table at {ALPHA:g}: **holds** (a significantly greater), "
        "**does not hold** (a significantly smaller), **undetermined** (neither, or not testable: missing "
        "runs, one seed, zero variance, NaN). d: Cohen's d_z of the paired differences (CI from the "
        "noncentral t), or Cohen's d with the pooled sd when unpaired (no CI). The rank test (Wilcoxon "
        "signed-rank / Mann-Whitney U) is reported as a check: with 5 pairs its smallest two-sided p is "
        "0.0625.",
        "",
        *claims_table(claims),
    ]
    record: dict[str, Any] = {"paper": claims_record(claims)}
    if sweep:
        best = max(sweep, key=lambda h: sweep[h].mean)
        at_64 = f"64: {fmt(sweep[64])}." if 64 in sweep else "64 not run."
        lines += ["", "Hidden-width sweep (the paper: width 64 is the best CMARL width): best measured "
                      f"width {best} ({fmt(sweep[best])}); {at_64}"]
    controls = ingredient_claims(results, frac)
    if controls:
        lines += ["", "## Controls: which ingredient explains a difference (final total reward)", "",
                  "Each claim compares two runs that differ in one ingredient only (docs/training.md "
                  f"\"Controls\"); Holm's correction over the {len(controls)} claims of this table.", "",
                  *claims_table(controls)]
        record["controls"] = claims_record(controls)
    if static:
        lines += ["", "## How close each run comes to the user-blind ceiling (greedy)", "",
                  "Greedy support of the trained fleet in its training environment (the ideal env but for "
                  "the noise-trained runs), 100 evaluation episodes per seed; the static references hover "
                  "in the ideal env.", "",
                  *ceiling_rows(results, static.get("tiling", {}).get("mean_support_rate"),
                                static.get("kmeans", {}).get("mean_support_rate"), fmt)]
    (Path(root) / REPORT_JSON).write_text(json.dumps({"claims_tables": record}, indent=1) + "\n")
    if prestated is not None:
        decided = evaluate_claims(prestated, results, frac)
        lines += ["", *claims_section(prestated, decided)]
        (Path(root) / CLAIMS_JSON).write_text(json.dumps(claims_json(prestated, decided), indent=1) + "\n")
    lines += ["", "## Figures", ""] + [f"![{f}]({f})" for f in figures]
    path = Path(root) / "results.md"
    path.write_text("\n".join(lines) + "\n")
    return path
