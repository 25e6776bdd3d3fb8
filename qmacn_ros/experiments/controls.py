"""The report's sections on the controls and the ceiling (docs/training.md "Controls", issue 14 items 4-5).

Each control changes one ingredient of QMACN or CMARL (docs/training.md "Controls"); the ingredient
claims below compare two runs that differ in that ingredient only, paired on their shared seeds, and are
Holm-corrected together as one table (separately from the paper's claims). The ceiling table puts every
run's greedy support in its training env (eval_trained: the ideal env but for the noise-trained
benchmarks, which are evaluated in their own noise) next to the best user-blind static tiling (the
most that actors which never see the users can serve) and the k-means oracle.
"""

from __future__ import annotations

from collections.abc import Callable

from qmacn_ros.experiments.aggregate import Results, Summary
from qmacn_ros.experiments.plan import run_label
from qmacn_ros.interface.benchmarks import LABELS

#: (ingredient, a, b): "a > b in final total reward" isolates the ingredient (a and b differ in it only)
INGREDIENT_CLAIMS: tuple[tuple[str, str, str], ...] = (
    ("quantum critic over MLP critic, both with quantum actors", "qmacn", "qmacn_mlp_critic"),
    ("quantum critic over MLP critic, both with MLP actors", "cmarl_quantum_critic", "cmarl"),
    ("a learned critic over a constant baseline, quantum actors", "qmacn", "qmacn_constant_critic"),
    ("quantum actors over MLP actors, both with the MLP critic", "qmacn_mlp_critic", "cmarl"),
    ("quantum actors over MLP actors with bounded logits, MLP critic", "qmacn_mlp_critic", "mlp_bounded"),
    ("bounded logits (beta_a) over unbounded ones, MLP actors and critic", "mlp_bounded", "cmarl"),
    ("the paper's CMARL width 64 over the parameter-matched width", "cmarl_w64", "cmarl"),
    ("QMACN over CMARL at width 64", "qmacn", "cmarl_w64"),
)


def ingredient_claims(results: Results, frac: float) -> list[tuple[str, Summary, Summary]]:
    """The claims of :data:`INGREDIENT_CLAIMS` whose two runs both have finished seeds."""
    def final(name: str) -> Summary:
        return results.final(name, "total_reward", frac)

    return [
        (f"{text} ({LABELS[a]} > {LABELS[b]})", final(a), final(b))
        for text, a, b in INGREDIENT_CLAIMS
        if results.metrics.get(a) and results.metrics.get(b)
    ]


def ceiling_rows(results: Results, ceiling: float | None, oracle: float | None,
                 fmt: Callable[[Summary], str]) -> list[str]:
    """Markdown rows: every run's greedy support (its training env, its trained networks) against the ceiling
    (ideal env)."""
    lines = [
        "| run | greedy support (trained) | share of the user-blind ceiling | best seed | untrained |",
        "|---|---|---|---|---|",
    ]
    for name in results.names():
        trained = results.eval_value(name, "trained", "mean_support_rate")
        if trained.n == 0:
            continue
        untrained = results.eval_value(name, "untrained", "mean_support_rate")
        share = best = "n/a"
        if ceiling:
            share = f"{trained.mean / ceiling:.0%}"
            best = f"{max(trained.values) / ceiling:.0%}"
        lines.append(f"| {run_label(name)} | {fmt(trained)} | {share} | {best} | "
                     f"{fmt(untrained) if untrained.n else '-'} |")
    for label, value in (("best user-blind tiling (the ceiling)", ceiling), ("k-means (an oracle)", oracle)):
        if value is not None:
            lines.append(f"| {label}, static | {value:.3g} | {value / ceiling:.0%} | | |" if ceiling else
                         f"| {label}, static | {value:.3g} | | | |")
    return lines
