"""``qmacn-env-info --config FILE [--config FILE ...] [--uavs M] [--users N] [--json]``: the derived figures
of each profile's ``env`` section (env/info.py: links, energy, the k-means, tiling and random-walk support
that say whether the world is trivial or hopeless at its scale, docs/environment.md "Scale profiles") and
its networks' cost at that scale (network_cost.py: qubits, parameters, blocks, gates, two-qubit gates,
depth of the actor and the critic, the numbers of ``qmacn-qasm --stats``)."""

from __future__ import annotations

import argparse
import json
import sys

from qmacn_ros.env.config import load_env_config, with_scale
from qmacn_ros.env.info import derived_figures
from qmacn_ros.experiments.network_cost import profile_network_stats
from qmacn_ros.schema import ConfigError


def report(path: str, uavs: int | None, users: int | None, seeds: int, seed: int) -> dict:
    """The env figures of the profile at ``path`` under --uavs/--users, with ``networks``: its cost."""
    env = with_scale(load_env_config(path), uavs, users)
    networks = profile_network_stats(path, env)
    figures = derived_figures(env, seeds, seed)
    figures["networks"] = {"actor": networks["actor"], "critic": networks["critic"]}
    return figures


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="qmacn-env-info", description=__doc__.split("\n")[0])
    parser.add_argument("--config", required=True, action="append",
                        help="profile YAML (its env, actor, critic and training sections); repeat it for "
                             "several profiles")
    parser.add_argument("--uavs", type=int, default=None, metavar="M", help="override env.world.n_uavs")
    parser.add_argument("--users", type=int, default=None, metavar="N", help="override env.world.n_users")
    parser.add_argument("--json", action="store_true", help="print JSON (several profiles: by path)")
    parser.add_argument("--seeds", type=int, default=8, help="episodes for the placement figures (>= 1)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.seeds < 1:
        parser.error(f"--seeds must be >= 1, got {args.seeds}")
    try:
        reports = {path: report(path, args.uavs, args.users, args.seeds, args.seed) for path in args.config}
    except ConfigError as exc:
        print(f"qmacn-env-info: invalid config: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(reports[args.config[0]] if len(reports) == 1 else reports, indent=2))
        return 0
    for path, figures in reports.items():
        if len(reports) > 1:
            print(f"== {path}")
        _print_figures(figures)
    return 0


def _print_figures(figures: dict) -> None:
    for key, value in figures.items():
        if key in ("warnings", "networks"):
            continue
        text = f"{value:.6g}" if isinstance(value, float) else str(value)
        print(f"{key:32s} {text}")
    for role, stats in figures["networks"].items():
        print(f"{role + ' network':32s} " + ", ".join(f"{k} {v}" for k, v in stats.items()))
    for warning in figures["warnings"]:
        print(f"WARNING: {warning}")


if __name__ == "__main__":
    sys.exit(main())
