"""The update-schedule study (#14): which ``updates_per_episode`` to run at full scale, chosen on seeds
that are not reported elsewhere.

    qmacn-results schedule docs/results/schedule     # -> results.md + schedule.json there

The folder holds one subfolder per schedule (``u1``, ``u4``, ...), each with the ``profile.yaml`` and the
``raw.tar.xz`` that ``qmacn-results pack`` wrote from one ``qmacn-experiment`` folder. All
schedules share their seeds, so each run is paired with the same seed's run under the baseline schedule
(same training and evaluation episodes). Per algorithm and schedule: the final training total reward
(last ``experiment.final_fraction`` of the episodes, the headline of docs/results.md), the greedy
support rate of the trained fleet on the shared evaluation episodes, and each schedule against the
baseline (paired t / Wilcoxon, Holm over the table). The selection rule, fixed before the runs: the
schedule with the highest mean final total reward of QMACN.

A study on seeds that are reported (a full-scale comparison of schedules already chosen) selects
nothing: its folder holds a ``study.yaml`` with ``selects: false``, and its report names the best
schedule without calling it a selection (settings are chosen on seeds that are not reported).
"""

from __future__ import annotations

import json
import re
import tarfile
import tempfile
from pathlib import Path

import yaml

from qmacn_ros.experiments.aggregate import Results, Summary
from qmacn_ros.experiments.plan import experiment_plan, rename_old_run_folders
from qmacn_ros.experiments.report import claims_record, claims_table, fmt
from qmacn_ros.interface.benchmarks import BENCHMARKS
from qmacn_ros.interface.profile import load_config
from qmacn_ros.schema import ConfigError

ARCHIVE = "raw.tar.xz"
SELECTED_ALGO = "qmacn"
STUDY_FILE = "study.yaml"  # optional: {selects: false} for a comparison on reported seeds
RULE = f"highest mean final total reward of {SELECTED_ALGO}"
# runs that do not learn get no schedule claims (their rows are equal by construction)
UNTRAINED = frozenset(name for name, b in BENCHMARKS.items() if b.algo == "random")


def selects(study: Path) -> bool:
    """Whether the study selects a schedule (its study.yaml, if any, says ``selects: false`` otherwise)."""
    path = study / STUDY_FILE
    if not path.is_file():
        return True
    data = yaml.safe_load(path.read_text())
    flag = data.get("selects") if isinstance(data, dict) and set(data) == {"selects"} else None
    if not isinstance(flag, bool):
        raise ConfigError("", f"{path}: expected a mapping with only the boolean field 'selects'")
    return flag


def schedule_folders(study: Path) -> list[Path]:
    """Every ``uN`` subfolder holding an archive and its profile."""
    found = [d for d in study.iterdir() if re.fullmatch(r"u\d+", d.name)
             and (d / ARCHIVE).is_file() and (d / "profile.yaml").is_file()]
    if not found:
        raise ConfigError("", f"{study}: no uN/ folder with {ARCHIVE} and profile.yaml")
    return found


def load_schedule(folder: Path, tmp: Path) -> tuple[int, dict[str, dict[str, Summary]], dict]:
    """Unpack one schedule's runs; per run name the final total reward and greedy support summaries."""
    project = load_config(folder / "profile.yaml")
    rounds = project.training.updates_per_episode
    if folder.name != f"u{rounds}":
        raise ConfigError("", f"{folder}: its profile has updates_per_episode {rounds}, "
                              "the folder says otherwise")
    root = tmp / folder.name
    with tarfile.open(folder / ARCHIVE, "r:xz") as tar:
        tar.extractall(root, filter="data")
    rename_old_run_folders(root)
    results = Results(root, experiment_plan(project))
    fraction = project.experiment.final_fraction
    table = {name: {"final_total_reward": results.final(name, "total_reward", fraction),
                    "greedy_support": results.eval_value(name, "trained", "mean_support_rate")}
             for name in results.names()}
    setting = {"episodes": project.experiment.episodes, "seeds": sorted(results.seeds.get(SELECTED_ALGO, []))}
    return rounds, table, setting


def _summary_json(s: Summary) -> dict:
    return {"mean": s.mean, "ci95_half_width": s.half_width, "n": s.n, "values": list(s.values),
            "seeds": list(s.keys)}


def _table(loaded: list) -> list[str]:
    rows = ["| algorithm | updates per episode | final total reward | greedy support rate |",
            "|---|---|---|---|"]
    # the runs every schedule has (a schedule's folder may hold more benchmarks than the study compares)
    for algo in sorted(set.intersection(*({*table} for _, table, _ in loaded))):
        rows += [f"| {algo} | {u} | {fmt(t[algo]['final_total_reward'])} | {fmt(t[algo]['greedy_support'])} |"
                 for u, t, _ in loaded]
    return rows


def _claims(loaded: list) -> list[tuple[str, Summary, Summary]]:
    """Each schedule > the baseline (the first) per trained run and metric; QMACN > CMARL per schedule."""
    base_u, base, _ = loaded[0]
    claims = []
    for algo in sorted(set(base) - UNTRAINED):
        for u, table, _ in loaded[1:]:
            for key, label in (("final_total_reward", "final reward"), ("greedy_support", "greedy support")):
                if algo in table:
                    text = f"{algo} {label}: {u} > {base_u} rounds"
                    claims.append((text, table[algo][key], base[algo][key]))
    for u, table, _ in loaded:
        if "qmacn" in table and "cmarl" in table:
            claims.append((f"final reward at {u} rounds: qmacn > cmarl", table["qmacn"]["final_total_reward"],
                           table["cmarl"]["final_total_reward"]))
    return claims


def _verdict_line(chosen: int, selecting: bool) -> str:
    if selecting:
        return f"**Selected** ({RULE}): **{chosen} update rounds per episode**."
    return (f"{RULE.capitalize()} here: {chosen} update rounds per episode "
            "(a comparison on reported seeds, not a selection: the schedule was chosen on other seeds).")


def build(study: Path) -> Path:
    """study/results.md and study/schedule.json from every schedule's archive."""
    with tempfile.TemporaryDirectory() as tmp:
        loaded = sorted((load_schedule(d, Path(tmp)) for d in schedule_folders(study)), key=lambda x: x[0])
    means = {u: t[SELECTED_ALGO]["final_total_reward"].mean for u, t, _ in loaded if SELECTED_ALGO in t}
    chosen = max(means, key=means.get)
    selecting = selects(study)
    claims = _claims(loaded)
    settings = ", ".join(f"u{u}: {s['episodes']} episodes, seeds {s['seeds']}" for u, _, s in loaded)
    lines = [f"# Update-schedule study ({', '.join(str(u) for u, _, _ in loaded)} update rounds per episode)",
             "", f"Generated by `qmacn-results schedule {study}` from the `uN/raw.tar.xz` "
             f"archives. {settings}.", "", *_table(loaded), "",
             "Each schedule against the baseline and QMACN against CMARL at each schedule (paired by seed; "
             "Holm over this table):", "", *claims_table(claims), "",
             _verdict_line(chosen, selecting)]
    out = study / "results.md"
    out.write_text("\n".join(lines) + "\n")
    key = "selected_updates_per_episode" if selecting else "best_updates_per_episode"
    data = {key: chosen, "rule": RULE,
            "schedules": {str(u): {"setting": s, "runs": {n: {k: _summary_json(v) for k, v in r.items()}
                                                         for n, r in table.items()}}
                          for u, table, s in loaded},
            "claims": claims_record(claims)}
    (study / "schedule.json").write_text(json.dumps(data, indent=1) + "\n")
    print(f"wrote {out} and {study / 'schedule.json'}: {key} {chosen}")
    return out
