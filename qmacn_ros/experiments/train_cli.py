"""qmacn-train: one training run (then its greedy evaluations) into a folder.

qmacn-train --config config/default.yaml --algo qmacn --noise dual --episodes 10000 --seed 0 --out runs/q
qmacn-train --config config/scale16.yaml --algo qmacn --uavs 12 --users 75 --out runs/q12
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import get_args

from qmacn_ros.env.config import NOISE_REGIMES, NoiseMode
from qmacn_ros.experiments.arguments import (
    add_scale_arguments,
    non_negative_int,
    positive_float,
    positive_int,
)
from qmacn_ros.experiments.runs import RunSpec
from qmacn_ros.experiments.trainer import train
from qmacn_ros.interface.scale import load_scaled
from qmacn_ros.learning.algorithms import ALGORITHM_NAMES, recipe
from qmacn_ros.schema import ConfigError


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="qmacn-train", description=__doc__.split("\n")[0])
    p.add_argument("--config", required=True, help="profile YAML (e.g. config/default.yaml)")
    p.add_argument("--algo", required=True, choices=ALGORITHM_NAMES,
                   help="qmacn, cmarl, a control (docs/training.md \"Controls\") or random")
    p.add_argument("--noise", default="none", choices=get_args(NoiseMode),
                   help="noise of the training environment")
    p.add_argument("--regime", default=None, choices=NOISE_REGIMES,
                   help="noise regime (default: the profile's env.noise.regime)")
    p.add_argument("--episodes", type=positive_int, default=None, help="default: experiment.episodes")
    p.add_argument("--seed", type=non_negative_int, default=0)
    p.add_argument("--out", required=True, help="run folder (resumed if it holds an unfinished run)")
    p.add_argument("--lr-actor", type=positive_float, default=None, help="override training.lr_actor")
    p.add_argument("--hidden", type=positive_int, default=None, help="CMARL hidden width (default: matched)")
    p.add_argument(
        "--stop-after",
        type=positive_int,
        default=None,
        help="checkpoint and exit once this many episodes are done (resume later)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_scale_arguments(p)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        project = load_scaled(args.config, args.uavs, args.users)
    except ConfigError as exc:
        print(f"qmacn-train: error: {exc}", file=sys.stderr)
        return 2
    if args.hidden is not None and (args.algo == "random" or (recipe(args.algo).actor == "quantum"
                                    and recipe(args.algo).critic == "quantum")):
        print("qmacn-train: error: --hidden applies to algorithms with MLPs only", file=sys.stderr)
        return 2
    episodes = args.episodes or project.experiment.episodes
    name = args.algo if args.noise == "none" else f"{args.algo}_{args.noise}"
    spec = RunSpec(
        name, args.algo, args.noise, args.seed, episodes, lr_actor=args.lr_actor,
        classical_hidden=args.hidden, regime=args.regime,
    )
    try:
        outcome = train(
            project,
            spec,
            args.out,
            progress_position=None if args.no_progress else 0,
            stop_after_episodes=args.stop_after,
        )
    except (ConfigError, ValueError) as exc:
        print(f"qmacn-train: error: {exc}", file=sys.stderr)
        return 2
    if not outcome.completed:
        print(f"stopped after {outcome.episodes_done} episodes; run the same command again to resume")
        return 0
    summary = json.loads((outcome.directory / "summary.json").read_text())
    print(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
