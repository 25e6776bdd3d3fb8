"""``qmacn-hardware eval --resume``: one result file per policy, so that a long study resumes per policy.

Each evaluated policy is written to ``OUT/policies/seed<S>.json`` (S: its run seed) with the study
config (less the policy list) and the backends it ran; a later run with the same config finds the
file and does not evaluate that policy again. A file made with another config, other backends or
another run seed is refused (ConfigError), never mixed into the tables.
"""

from __future__ import annotations

import json
from pathlib import Path

from qmacn_ros.schema import ConfigError

PARTS = "policies"


def part_path(out: Path, seed: int) -> Path:
    """The result file of the policy with run seed ``seed`` under study folder ``out``."""
    return out / PARTS / f"seed{seed}.json"


def study_key(config: dict, backends: list[str]) -> dict:
    """What a part must share with the study to be reused: the config without its policies, the backends."""
    plain = json.loads(json.dumps({k: v for k, v in config.items() if k != "policies"}))
    return {"config": plain, "backends": list(backends)}


def load_part(path: Path, key: dict, seed: int) -> dict | None:
    """The finished result of the policy of run seed ``seed`` at ``path`` (None: not there); ConfigError
    if it is another study's (the policy file itself may have moved: a rebuild from an unpacked copy)."""
    if not path.is_file():
        return None
    part = json.loads(path.read_text())
    if part.get("study") != key or part.get("policy", {}).get("seed") != seed:
        raise ConfigError("--resume", f"{path} holds another study's result (config, backends or run seed "
                                      "differ): remove it or choose another --out")
    return part["policy"]


def save_part(path: Path, key: dict, policy: dict) -> None:
    """Write one policy's result (atomically: a killed run leaves no half file)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps({"study": key, "policy": policy}, indent=1))
    tmp.replace(path)


__all__ = ["PARTS", "load_part", "part_path", "save_part", "study_key"]
