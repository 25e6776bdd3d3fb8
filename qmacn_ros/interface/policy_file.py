"""A given policy for the fleet: the learner's ``policy_file`` parameter, its files, and their export.

The learner (``-p policy_file:=PATH``) loads its M actors' parameters from PATH before it publishes
version 1, so the agents fly that policy (it reaches them by the transient-local
``/fleet/actor_parameters`` topic like any other version). PATH is either

* a checkpoint of this project (:func:`qmacn_ros.learning.checkpoint.load_checkpoint`: a run's
  ``final.pt``, a fleet learner's ``learner.pt``), of which only ``actors`` and ``architecture`` are used;
* or a **policy file** (:func:`export_policy`, ``scripts/export_policy.py``): a ``torch.save``d dict,
  loadable with ``torch.load(path, weights_only=True)``, a few KB::

    {"format": "qmacn_ros.policy", "policy_format": 1, "algo": "qmacn",
     "actors": [state_dict per UAV], "architecture": {"actors": [str per UAV], "critic": str},
     "config": <the plain profile dict of the run>,
     "source": {"checkpoint", "run_dir", "run_name", "seed", "noise", "algo", "episodes_done",
                "episodes", "commit", "profile_digest", "env_digest", "checkpoint_sha256",
                "exported_utc", "note"}}

Either way the file must be of the fleet's algorithm (its ``algo``, the learner's ``algo`` parameter),
hold exactly one actor per UAV of the fleet's profile, and every actor's architecture string must equal
the fleet's network's (``architecture()``); otherwise, or when the file is missing or not loadable,
:func:`load_into` raises :class:`~qmacn_ros.schema.ConfigError` naming ``learner.policy_file``
(the node exits 2).

``scripts/fleet.sh --policy trained|untrained|FILE`` resolves its argument with :func:`resolve` and
checks it with ``python -m qmacn_ros.tools.policy_check check`` before it starts anything. ``trained`` is
the policy shipped with the package for the fleet's algorithm: ``share/qmacn_ros/policies/<algo>_default.pt``
(installed by setup.py from the source tree's ``policies/``; the source tree's file when the package is
not installed). Only QMACN's, ``qmacn_default.pt``, is shipped. No rclpy here (tested in
``test/test_fleet_policy_file.py``).
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import hashlib
import json
import subprocess
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from qmacn_ros.schema import ConfigError

PARAMETER = "learner.policy_file"
FORMAT = "qmacn_ros.policy"
POLICY_FORMAT = 1
TRAINED, UNTRAINED, DEFAULT = "trained", "untrained", "default"
SHIPPED_NAME = "qmacn_default.pt"  # the shipped policy of algorithm A is A_default.pt (shipped_name)
SOURCE_ROOT = Path(__file__).resolve().parents[2]
SOURCE_POLICY = SOURCE_ROOT / "policies" / SHIPPED_NAME


def shipped_name(algo: str) -> str:
    return f"{algo}_default.pt"


@dataclass(frozen=True)
class PolicyInfo:
    """What :func:`load_into` loaded: the file, its kind (``policy``/``checkpoint``) and provenance."""

    path: Path
    kind: str
    algo: str
    source: dict
    warnings: tuple[str, ...] = ()

    def describe(self) -> str:
        s = self.source
        parts = [f"{self.kind} {self.path}", f"algo {self.algo}"]
        for key in ("run_dir", "seed", "noise", "episodes_done", "commit", "profile_digest"):
            if s.get(key) not in (None, ""):
                value = s[key][:12] if key == "profile_digest" else s[key]
                parts.append(f"{key} {value}")
        return ", ".join(parts)


# ---------------------------------------------------------------------------------------- digests
def config_digest(config: Any) -> str:
    """SHA-256 of a plain (JSON-able) config dict, keys sorted: equal dicts give equal digests."""
    text = json.dumps(config, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def file_sha256(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


# ---------------------------------------------------------------------------------------- reading
def read_policy(path: str | Path) -> tuple[dict, str]:
    """The dict in ``path`` and its kind (``policy`` or ``checkpoint``); ValueError when it is neither."""
    path = Path(path).expanduser()
    if not path.is_file():
        raise ValueError(f"policy file not found: {path}")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # truncated, not a torch file, unsafe pickle
        raise ValueError(f"{path} is not a loadable torch file: {exc}") from exc
    if not isinstance(data, dict):
        raise ValueError(f"{path}: not a policy file or checkpoint (a {type(data).__name__})")
    if data.get("format") == FORMAT:
        if data.get("policy_format") != POLICY_FORMAT:
            raise ValueError(f"{path}: policy file format {data.get('policy_format')!r}, "
                             f"this code reads {POLICY_FORMAT}")
        kind = "policy"
    elif data.get("format") == 1 and "critic" in data and "progress" in data:
        kind = "checkpoint"
    else:
        raise ValueError(f"{path}: neither a qmacn_ros policy file nor a qmacn_ros checkpoint")
    actors, arch = data.get("actors"), data.get("architecture")
    if not isinstance(actors, list) or not actors or not all(isinstance(a, Mapping) for a in actors):
        raise ValueError(f"{path}: holds no actors (algo {data.get('algo')!r})")
    if not isinstance(arch, Mapping) or not isinstance(arch.get("actors"), list) \
            or len(arch["actors"]) != len(actors):
        raise ValueError(f"{path}: lacks the actors' architecture strings")
    return data, kind


def source_of(data: dict, kind: str) -> dict:
    if kind == "policy":
        return dict(data.get("source") or {})
    progress = data.get("progress") or {}
    config = data.get("config")
    return {"seed": progress.get("seed"), "noise": progress.get("noise"),
            "episodes_done": progress.get("episodes_done", progress.get("episodes")),
            "profile_digest": config_digest(config) if config is not None else None}


def load_into(path: str | Path, actors: Sequence[torch.nn.Module], profile: str | Path | None = None,
              parameter: str = PARAMETER, algo: str | None = None) -> PolicyInfo:
    """Load the actors' parameters of ``path`` into ``actors`` (in place) after checking that the file
    is of the fleet's ``algo`` (when given) and has one actor per network with the same architecture
    string and tensor shapes.

    ``profile`` (the fleet's profile YAML, optional) is compared with the file's ``config``, both
    validated with their defaults filled in: a different ``env`` section is a warning in the result
    (the policy flies, but was trained on another world or noise).
    Every failure is a :class:`ConfigError` naming ``parameter``; ``actors`` are left unchanged then.
    """
    path = Path(path).expanduser()
    try:
        data, kind = read_policy(path)
    except ValueError as exc:
        raise ConfigError(parameter, str(exc)) from exc
    if algo is not None and data.get("algo") != algo:
        raise ConfigError(parameter, f"{path} is a {data.get('algo')!r} policy, the fleet flies {algo!r} "
                                     f"(fleet.sh --algo {data.get('algo')} flies it)")
    wanted = [a.architecture() for a in actors]
    have = list(data["architecture"]["actors"])
    if len(have) != len(wanted):
        raise ConfigError(parameter, f"{path} holds {len(have)} actors, the fleet has {len(wanted)} UAVs")
    for m, (h, w) in enumerate(zip(have, wanted, strict=True)):
        if h != w:
            raise ConfigError(parameter, f"{path}: actor {m} is {h!r}, the fleet's profile builds {w!r}")
    staged = []
    for m, (actor, state) in enumerate(zip(actors, data["actors"], strict=True)):
        own = actor.state_dict()
        if set(state) != set(own) or any(tuple(state[k].shape) != tuple(own[k].shape) for k in own):
            raise ConfigError(parameter, f"{path}: actor {m}'s tensors "
                                         f"{ {k: tuple(v.shape) for k, v in state.items()} } do not fit "
                                         f"the network's { {k: tuple(v.shape) for k, v in own.items()} }")
        if not all(torch.isfinite(v).all() for v in state.values() if v.is_floating_point()):
            raise ConfigError(parameter, f"{path}: actor {m} has non-finite parameters")
        staged.append(state)
    for actor, state in zip(actors, staged, strict=True):  # all checked: now load
        actor.load_state_dict(state)
    warnings = []
    if profile is not None:
        differs = _env_differs(data.get("config"), profile)
        if differs:
            warnings.append(f"{path}: {differs}")
    return PolicyInfo(path, kind, str(data.get("algo", "?")), source_of(data, kind), tuple(warnings))


def env_digest(config: Mapping) -> str:
    """The environment digest (:func:`qmacn_ros.interface.profile.env_digest`) of a plain profile dict,
    validated with its defaults filled in."""
    from qmacn_ros.interface import profile

    return profile.env_digest(profile.project_config(dict(config)).env)


def _env_digest_or_none(config: Any) -> str | None:
    try:
        return env_digest(config) if isinstance(config, Mapping) else None
    except (ValueError, TypeError):
        return None


def _env_differs(theirs: Any, profile: str | Path) -> str:
    from qmacn_ros.schema import load_yaml

    if not isinstance(theirs, Mapping):
        return "holds no profile: cannot tell whether it was trained on the fleet's world"
    try:
        if env_digest(theirs) == env_digest(load_yaml(profile)):
            return ""
    except (ValueError, TypeError) as exc:
        return f"its profile cannot be compared with the fleet's ({exc})"
    return "trained on another env section (world, noise, ...) than the fleet's profile"


# ---------------------------------------------------------------------------------------- shipped file
def shipped_policy(algo: str = "qmacn") -> Path | None:
    """The installed share/qmacn_ros/policies/<algo>_default.pt, else the source tree's; None if neither."""
    name = shipped_name(algo)
    candidates = []
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
        with contextlib.suppress(PackageNotFoundError):
            candidates.append(Path(get_package_share_directory("qmacn_ros")) / "policies" / name)
    except ImportError:
        pass
    candidates.append(SOURCE_ROOT / "policies" / name)
    return next((p for p in candidates if p.is_file()), None)


def resolve(spec: str, training_episodes: int, algo: str = "qmacn") -> tuple[Path | None, str]:
    """``fleet.sh --policy SPEC``: the file to load (None: the seed's initial networks) and a sentence.

    ``trained``: the shipped file of ``algo`` (an error when there is none); ``untrained``: none;
    ``default`` (no ``--policy``): the shipped file with ``--training 0`` if it exists, else none;
    anything else: a path.
    """
    if spec == UNTRAINED:
        return None, "untrained: the seed's initial networks"
    if spec in (TRAINED, DEFAULT, ""):
        shipped = shipped_policy(algo)
        if spec == TRAINED and shipped is None:
            raise ValueError(f"--policy trained: no shipped {algo} policy (share/qmacn_ros/policies/"
                             f"{shipped_name(algo)} or {SOURCE_ROOT / 'policies' / shipped_name(algo)}); "
                             f"export one with scripts/export_policy.py")
        if spec == TRAINED:
            return shipped, f"trained: the shipped policy {shipped}"
        if training_episodes > 0:
            return None, "untrained: the seed's initial networks (training runs start from them)"
        if shipped is None:
            return None, (f"untrained: the seed's initial networks (no shipped {algo} policy "
                          f"share/qmacn_ros/policies/{shipped_name(algo)} found)")
        return shipped, f"trained: the shipped policy {shipped} (the default with --training 0)"
    path = Path(spec).expanduser()
    return path.resolve() if path.exists() else path, f"the policy file {path}"


# ---------------------------------------------------------------------------------------- export
def git_commit(directory: Path) -> str | None:
    try:
        out = subprocess.run(["git", "-C", str(directory), "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return (out.stdout.strip() or None) if out.returncode == 0 else None


def policy_dict(checkpoint_path: str | Path, commit: str | None = None, note: str = "") -> dict:
    """The policy file of a checkpoint (actors, architecture, config, provenance; no critic, optimizers,
    buffer or RNG). ``commit``: the commit the run was trained at, if known; else the commit of the
    source tree doing the export is recorded as ``export_commit`` and ``commit`` stays None."""
    checkpoint_path = Path(checkpoint_path).expanduser().resolve()
    data, kind = read_policy(checkpoint_path)
    if kind != "checkpoint":
        raise ValueError(f"{checkpoint_path} is a policy file already, not a checkpoint")
    progress = data.get("progress") or {}
    config = data.get("config")
    run_dir = checkpoint_path.parent
    summary = run_dir / "summary.json"
    run_summary = json.loads(summary.read_text()) if summary.is_file() else {}
    source = {
        "checkpoint": str(checkpoint_path),
        "checkpoint_sha256": file_sha256(checkpoint_path),
        "run_dir": str(run_dir),
        "run_name": progress.get("name", run_summary.get("name")),
        "algo": data.get("algo"),
        "seed": progress.get("seed", run_summary.get("seed")),
        "noise": progress.get("noise", run_summary.get("noise")),
        "episodes_done": progress.get("episodes_done"),
        "episodes": progress.get("episodes", run_summary.get("episodes")),
        "commit": commit,
        "export_commit": git_commit(SOURCE_ROOT),
        "profile_digest": config_digest(config) if config is not None else None,
        "env_digest": _env_digest_or_none(config),
        "exported_utc": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "note": note,
    }
    arch = data["architecture"]
    return {"format": FORMAT, "policy_format": POLICY_FORMAT, "algo": data.get("algo"),
            "actors": [{k: v.detach().clone() for k, v in a.items()} for a in data["actors"]],
            "architecture": {"actors": list(arch["actors"]), "critic": arch.get("critic", "")},
            "config": config, "source": source}


def export_policy(checkpoint_path: str | Path, out_path: str | Path, commit: str | None = None,
                  note: str = "") -> dict:
    """Write the policy file of ``checkpoint_path`` to ``out_path`` (atomically); returns its dict."""
    from qmacn_ros.learning.checkpoint import save_checkpoint

    body = policy_dict(checkpoint_path, commit, note)
    save_checkpoint(out_path, body)
    return body
