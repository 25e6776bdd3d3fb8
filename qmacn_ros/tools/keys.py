"""``qmacn-keys DIR [--uavs M] [--force] | DIR --new-run``: make a fleet's keys, or start a new run on them
(docs/fleet.md "Authentication", "Threat model").

The key files and what each node loads of them are :mod:`qmacn_ros.fleet.key_files`.
"""

from __future__ import annotations

import argparse
from collections.abc import Iterable
from pathlib import Path

from qmacn_ros.fleet.key_files import make_keys, new_run


def main(argv: Iterable[str] | None = None) -> int:
    """``qmacn-keys DIR [--uavs M] [--force] | DIR --new-run`` (docs/fleet.md "Authentication")."""
    parser = argparse.ArgumentParser(prog="qmacn-keys", description=(
        "Make a fleet's keys in DIR: learner.key/.pub (Ed25519, PEM), experience.key (HMAC-SHA256, hex, "
        "shared by the sim and the learner); per UAV, uav_<m>.key "
        "(HMAC-SHA256, hex, shared by agent m and the sim) and uav_<m>.sign/.pub (Ed25519, agent m's "
        "status); recorder.sign/.pub (Ed25519, the recorder's status); fleet.json (public-key "
        "fingerprints); run.id (this run's identity). Private files mode 0600."))
    parser.add_argument("dir", help="folder to write the keys into (created, mode 0700)")
    parser.add_argument("--uavs", type=int, default=None,
                        help="number of UAVs (default: the profile's)")
    parser.add_argument("--profile", default="", help="profile to take the number of UAVs from "
                                                      "(default: the embedded default profile)")
    parser.add_argument("--force", action="store_true", help="replace keys already in DIR")
    parser.add_argument("--new-run", action="store_true", help=(
        "keep DIR's keys, write a new run.id (scripts/fleet.sh does at every start: messages of earlier "
        "runs on these keys are then rejected) and add the recorder's keys if DIR lacks them"))
    args = parser.parse_args(None if argv is None else list(argv))
    if args.new_run:
        if not (Path(args.dir) / "fleet.json").is_file():
            print(f"qmacn-keys: {args.dir} holds no fleet's keys (make them with `qmacn-keys {args.dir}`)")
            return 1
        print(f"qmacn-keys: new run {new_run(args.dir):016x} on the keys in {args.dir}")
        return 0
    n_uavs = args.uavs
    if n_uavs is None:
        from qmacn_ros.env import load_env_config
        from qmacn_ros.interface.profile import resolve_profile

        n_uavs = load_env_config(str(resolve_profile(args.profile))).world.n_uavs
    if n_uavs < 1:
        parser.error(f"--uavs must be >= 1, got {n_uavs}")
    try:
        manifest = make_keys(args.dir, n_uavs, force=args.force)
    except FileExistsError as exc:
        print(f"qmacn-keys: {exc}")
        return 1
    keys = manifest["public_keys"]
    print(f"qmacn-keys: {n_uavs} UAVs' keys in {args.dir} (learner's public key "
          f"{keys['learner']['sha256'][:16]}...)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
