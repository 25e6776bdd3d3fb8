"""``qmacn-hardware``: the trained fleets on simulated hardware (``eval``) and the hardware cost (``cost``).

    qmacn-hardware eval [--config config/hardware.yaml] [--policy P ...] [--episodes N] [--out DIR]
                        [--resume]
    qmacn-hardware cost [--config config/hardware.yaml] [--out DIR] [--doc docs/quantum.md]

``eval`` writes DIR/eval.json (per-episode values of every policy and backend), eval.md and
eval.png (with --resume also one file per policy, DIR/policies/seed<S>.json, and a policy whose
file is there is not run again: hardware_parts.py); ``cost`` writes DIR/cost.json and cost.md and,
with --doc, regenerates that file's "On hardware terms" table. docs/quantum.md "On hardware terms".
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from qmacn_ros.experiments.arguments import positive_int
from qmacn_ros.experiments.hardware_config import HardwareConfig
from qmacn_ros.schema import ConfigError, build, load_yaml, replace, to_dict

if TYPE_CHECKING:
    from qmacn_ros.experiments.hardware_policies import TrainedFleet

DEFAULT_CONFIG = "config/hardware.yaml"


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="qmacn-hardware", description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    ev = sub.add_parser("eval", help="greedy episodes of trained fleets with <O> from hardware backends")
    co = sub.add_parser("cost", help="circuit executions, shots, gates and device time of a profile")
    for s in (ev, co):
        s.add_argument("--config", default=DEFAULT_CONFIG, help="study config (sections eval, cost)")
        s.add_argument("--out", default="docs/results/hardware", help="output folder")
    ev.add_argument("--policy", action="append", help="policy file, checkpoint or run folder (repeatable; "
                    "replaces eval.policies)")
    ev.add_argument("--episodes", type=positive_int, help="replaces eval.episodes")
    ev.add_argument("--backend", action="append", help="only the backends whose name starts with this")
    ev.add_argument("--resume", action="store_true", help="one result file per policy under OUT/policies; "
                    "policies whose file is there are not run again; the tables after each policy")
    co.add_argument("--doc", help="regenerate this file's generated cost section (docs/quantum.md)")
    return p


def load(args: argparse.Namespace) -> HardwareConfig:
    """The validated config with the command line's replacements."""
    config = build(HardwareConfig, load_yaml(args.config), "")
    if args.command == "eval":
        changes = {}
        if args.policy:
            changes["policies"] = tuple(args.policy)
        if args.episodes:
            changes["episodes"] = args.episodes
        if changes:
            config = dataclasses.replace(config, eval=replace(config.eval, "eval", **changes))
    return config


def evaluate_policy(fleet: TrainedFleet, chosen: list, config: HardwareConfig) -> dict:
    """One fleet on every chosen backend: its per-episode values and its table."""
    from qmacn_ros.experiments import hardware_eval as he

    runs = []
    for backend in chosen:
        run = he.evaluate_fleet(fleet, backend, config.eval)
        support = run.episodes["mean_support_rate"]
        print(f"{fleet.label} {run.backend}: support {sum(support) / len(support):.4f} "
              f"({run.cpu_s:.0f} s CPU)", file=sys.stderr, flush=True)
        runs.append(run)
    return {"label": fleet.label, "path": fleet.path, "seed": fleet.seed,
            "episodes": {r.backend: r.episodes for r in runs}, "table": he.policy_table(runs)}


def write_eval(config: HardwareConfig, policies: list[dict], out: Path) -> None:
    """eval.json, eval.md and eval.png of the policies evaluated so far."""
    from qmacn_ros.experiments import hardware_eval as he

    plain = to_dict(config.eval)
    plain["policies"] = [p["label"] for p in policies]
    result = {"config": plain, "policies": policies,
              "across": he.across_policies([p["table"] for p in policies])}
    out.mkdir(parents=True, exist_ok=True)
    (out / "eval.json").write_text(json.dumps(result, indent=1))
    (out / "eval.md").write_text(he.markdown(result))
    he.figure(result, str(out / "eval.png"))


def run_eval(config: HardwareConfig, out: Path, only: list[str] | None, resume: bool = False) -> None:
    from qmacn_ros.experiments import hardware_eval as he
    from qmacn_ros.experiments import hardware_parts as hp
    from qmacn_ros.experiments.hardware_policies import load_fleet

    fleets = [load_fleet(p) for p in config.eval.policies]  # every file checked before any episode runs
    chosen = [b for b in he.backends(config.eval) if not only or any(b.name.startswith(o) for o in only)]
    if only and (not chosen or chosen[0].name != "exact"):
        raise ConfigError("--backend", "the backends must include exact (the losses are against it)")
    seeds = [f.seed for f in fleets]
    if resume and len(set(seeds)) != len(seeds):
        raise ConfigError("--resume", f"the policies' run seeds repeat ({seeds}): one file per seed")
    key = hp.study_key(to_dict(config.eval), [b.name for b in chosen])
    policies = []
    for fleet in fleets:
        path = hp.part_path(out, fleet.seed)
        done = hp.load_part(path, key, fleet.seed) if resume else None
        if done is None:
            done = evaluate_policy(fleet, chosen, config)
            if resume:
                hp.save_part(path, key, done)
                write_eval(config, [*policies, done], out)   # the tables so far
        policies.append(done)
    write_eval(config, policies, out)


def run_cost(config: HardwareConfig, out: Path, doc: str | None) -> None:
    from qmacn_ros.experiments import hardware_cost as hc

    result = hc.study(config.cost)
    out.mkdir(parents=True, exist_ok=True)
    (out / "cost.json").write_text(json.dumps(result, indent=1))
    body = hc.markdown(result)
    (out / "cost.md").write_text(body + "\n")
    if doc:
        hc.write_section(Path(doc), body)


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        config = load(args)
        if args.command == "eval":
            run_eval(config, Path(args.out), args.backend, args.resume)
        else:
            run_cost(config, Path(args.out), args.doc)
    except (ConfigError, ValueError) as exc:
        print(f"qmacn-hardware: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
