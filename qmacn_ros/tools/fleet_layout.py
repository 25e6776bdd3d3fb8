"""fleet.sh's layout of a run: its profile under ``--uavs`` / ``--users`` and its agent processes.

    python -m qmacn_ros.tools.fleet_layout --profile P [--uavs M] [--users N] [--write FILE]
                                           [--agents-per-process K] [--cores C]

Prints ``M K`` on the first line, then one agent process a line: ``NAME UAV_IDS`` (``agent_0 0``,
``agents_0-3 0-3``). With ``--uavs`` or ``--users`` the profile is written to FILE (every node loads that
one file: the digest of the written profile, interface/scale.py). A bad count exits 2 naming it.
"""

from __future__ import annotations

import argparse
import os
import sys

from qmacn_ros.fleet.groups import agent_groups, default_agents_per_process, format_uav_ids, process_name
from qmacn_ros.interface.profile import resolve_profile
from qmacn_ros.interface.scale import load_scaled, write_profile
from qmacn_ros.schema import ConfigError


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m qmacn_ros.tools.fleet_layout",
                                description=__doc__.split("\n")[0])
    p.add_argument("--profile", default="", help="profile YAML (empty: the embedded default)")
    p.add_argument("--uavs", type=int, default=None)
    p.add_argument("--users", type=int, default=None)
    p.add_argument("--write", default="", help="where the scaled profile goes (needed with --uavs/--users)")
    p.add_argument("--agents-per-process", type=int, default=0, help="K (0: ceil(M / cores))")
    p.add_argument("--cores", type=int, default=0, help="cores for the default K (0: this machine's)")
    args = p.parse_args(argv)
    try:
        project = load_scaled(resolve_profile(args.profile), args.uavs, args.users)
        if args.uavs is not None or args.users is not None:
            if not args.write:
                p.error("--uavs/--users need --write FILE")
            write_profile(project, args.write)
        n_uavs = project.env.world.n_uavs
        per_process = args.agents_per_process or default_agents_per_process(
            n_uavs, args.cores or len(os.sched_getaffinity(0)))
        groups = agent_groups(n_uavs, min(per_process, n_uavs))
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(n_uavs, min(per_process, n_uavs))
    for group in groups:
        print(process_name(group), format_uav_ids(group))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
