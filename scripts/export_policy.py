#!/usr/bin/env python3
"""Extract a shippable policy file (the actors only, a few KB) from a run's checkpoint.

The policy file (layout: ``qmacn_ros/interface/policy_file.py``) holds the actors' state dicts, their
architecture strings, the run's profile and where it came from: the checkpoint (path, SHA-256), the run
folder and name, algo, seed, noise, episodes done, the training commit (``--commit``, when known), the
commit of the tree doing the export, the profile and env digests. The fleet flies it with
``scripts/fleet.sh --policy FILE`` (or ``-p policy_file:=FILE`` on the learner).

    python scripts/export_policy.py RUN_DIR/final.pt OUT.pt [--commit SHA] [--note TEXT]

The policy shipped with the package (``scripts/fleet.sh --policy trained``) is
``policies/qmacn_default.pt`` in the source tree, installed to ``share/qmacn_ros/policies/`` by
setup.py: export it there (``--out policies/qmacn_default.pt``) and re-run ``scripts/setup.sh``.
"""

from __future__ import annotations

import argparse
import json
import sys

from qmacn_ros.interface.policy_file import export_policy


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("checkpoint", help="a run's final.pt (or any checkpoint of this project)")
    parser.add_argument("out", help="the policy file to write")
    parser.add_argument("--commit", default=None, help="the commit the run was trained at (recorded)")
    parser.add_argument("--note", default="", help="a sentence recorded with it (how it was trained)")
    args = parser.parse_args(argv)
    try:
        body = export_policy(args.checkpoint, args.out, commit=args.commit, note=args.note)
    except ValueError as exc:
        print(f"export_policy: {exc}", file=sys.stderr)
        return 2
    print(json.dumps({"out": args.out, "algo": body["algo"], "actors": len(body["actors"]),
                      "architecture": body["architecture"]["actors"][0], "source": body["source"]},
                     indent=2, default=str))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
