"""``python -m qmacn_ros.tools.policy_check check SPEC``: ``scripts/fleet.sh --policy`` resolved and checked.

It loads the policy into the networks the fleet's profile builds, as the learner will
(:mod:`qmacn_ros.interface.policy_file`), before fleet.sh starts anything.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from qmacn_ros.env.mobile_access import N_ACTIONS
from qmacn_ros.fleet.settings import algorithms
from qmacn_ros.interface.policy_file import DEFAULT, PolicyInfo, file_sha256, load_into, resolve
from qmacn_ros.interface.profile import load_config, resolve_profile
from qmacn_ros.learning.algorithms import NetworkSizes, build_networks
from qmacn_ros.schema import ConfigError


def check(path: Path, profile: str, algo: str = "qmacn") -> PolicyInfo:
    """Load ``path`` into the networks the fleet's ``profile`` builds for ``algo`` (what the learner does)."""
    resolved = resolve_profile(profile)
    p = load_config(resolved)
    sizes = NetworkSizes(p.env.world.n_uavs, p.env.obs_dim, p.env.state_dim, N_ACTIONS)
    actors, _ = build_networks(algo, p.actor, p.critic, p.training, sizes, 0)
    return load_into(path, actors, resolved, algo=algo)


def main(argv: list[str] | None = None) -> int:
    """``python -m qmacn_ros.tools.policy_check check SPEC [--profile P] [--training N] [--algo A]
    [--write J]``: prints the file to load (empty line: none) on stdout, the sentence on stderr; exit 2
    naming the file when it cannot be flown."""
    parser = argparse.ArgumentParser(prog="python -m qmacn_ros.tools.policy_check")
    sub = parser.add_subparsers(dest="command", required=True)
    c = sub.add_parser("check", help="resolve and check fleet.sh's --policy")
    c.add_argument("spec")
    c.add_argument("--profile", default="")
    c.add_argument("--training", type=int, default=0)
    c.add_argument("--algo", default="qmacn", choices=algorithms(), help="the fleet's algorithm (--algo)")
    c.add_argument("--write", default="", help="write what was resolved (JSON) here")
    args = parser.parse_args(argv)
    try:
        path, sentence = resolve(args.spec, args.training, args.algo)
        info = check(path, args.profile, args.algo) if path is not None else None
    except (ValueError, ConfigError) as exc:
        print(f"policy: {exc}", file=sys.stderr)
        return 2
    print(f"policy: {sentence}" + (f" ({info.describe()})" if info else ""), file=sys.stderr)
    for warning in info.warnings if info else ():
        print(f"policy: warning: {warning}", file=sys.stderr)
    if args.write:
        record = {"spec": args.spec or DEFAULT, "file": str(path) if path else None, "sentence": sentence}
        if info is not None:
            record.update(kind=info.kind, algo=info.algo, sha256=file_sha256(path), source=info.source,
                          warnings=list(info.warnings))
        Path(args.write).write_text(json.dumps(record, indent=2, default=str) + "\n")
    print(path if path is not None else "")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
