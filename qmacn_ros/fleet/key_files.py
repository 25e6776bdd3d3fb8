"""A fleet's key files: their names, making them (``qmacn-keys``), loading them (mode-checked).

Private files are created mode 0600 from the start, the folder 0700; ``fleet.json`` lists the public
keys' fingerprints. Which node holds which key: :mod:`qmacn_ros.fleet.auth`.
"""

from __future__ import annotations

import hashlib
import json
import os
import secrets
from pathlib import Path
from typing import Any

from cryptography.hazmat.primitives import serialization
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey, Ed25519PublicKey

from qmacn_ros.interface.key_folder import (  # noqa: F401 (the readers every layer uses; re-exported)
    EXPERIENCE_KEY,
    HMAC_KEY_BYTES,
    RUN_FILE,
    load_hmac_key,
    load_run_id,
    read_key_file,
)
from qmacn_ros.schema import ConfigError

LEARNER_KEY = "learner.key"
LEARNER_PUB = "learner.pub"
MANIFEST = "fleet.json"
RECORDER_SIGN = "recorder.sign"  # Ed25519, the recorder's status
RECORDER_PUB = "recorder.pub"


def uav_key_name(m: int) -> str:
    """File name of UAV m's HMAC key (shared by agent m and the sim)."""
    return f"uav_{int(m)}.key"


def uav_sign_name(m: int) -> str:
    """File name of agent m's Ed25519 private key (its status messages); ``uav_<m>.pub`` is the public one."""
    return f"uav_{int(m)}.sign"


def uav_pub_name(m: int) -> str:
    return f"uav_{int(m)}.pub"


def public_raw(public: Ed25519PublicKey) -> bytes:
    return public.public_bytes(serialization.Encoding.Raw, serialization.PublicFormat.Raw)


def fingerprint(public: Ed25519PublicKey) -> str:
    """SHA-256 of the raw public key, hex (what ``fleet.json`` lists)."""
    return hashlib.sha256(public_raw(public)).hexdigest()


def _write_private(path: Path, data: bytes) -> None:
    """Create ``path`` with mode 0600 from the start (never readable by others, not even briefly)."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "wb") as f:
        f.write(data)
    os.chmod(path, 0o600)  # against a umask that removed bits the open asked for (never adds any)


def make_keys(directory: str | os.PathLike, n_uavs: int, *, force: bool = False) -> dict[str, Any]:
    """Write a fleet's keys into ``directory`` (mode 0700); private files 0600. Returns the manifest.

    Existing key files are an error unless ``force`` (then they are replaced by new ones).
    """
    if n_uavs < 1:
        raise ValueError(f"a fleet has at least one UAV, got {n_uavs}")
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    os.chmod(d, 0o700)
    names = [LEARNER_KEY, LEARNER_PUB, EXPERIENCE_KEY, MANIFEST, RECORDER_SIGN, RECORDER_PUB, RUN_FILE]
    names += [f(m) for m in range(n_uavs) for f in (uav_key_name, uav_sign_name, uav_pub_name)]
    present = [n for n in names if (d / n).exists()]
    if present and not force:
        raise FileExistsError(f"{d} already holds keys ({', '.join(present)}); use --force to replace them")
    for n in present:
        (d / n).unlink()
    manifest: dict[str, Any] = {"format": 1, "n_uavs": int(n_uavs), "public_keys": {}}
    roles = [("learner", LEARNER_KEY, LEARNER_PUB), ("recorder", RECORDER_SIGN, RECORDER_PUB)]
    roles += [(f"uav_{m}", uav_sign_name(m), uav_pub_name(m)) for m in range(n_uavs)]
    for role, key_name, pub_name in roles:
        manifest["public_keys"][role] = _write_pair(d, key_name, pub_name)
    for name in [EXPERIENCE_KEY] + [uav_key_name(m) for m in range(n_uavs)]:
        _write_private(d / name, (secrets.token_bytes(HMAC_KEY_BYTES).hex() + "\n").encode())
    (d / MANIFEST).write_text(json.dumps(manifest, indent=2) + "\n")
    new_run(d)
    return manifest


def _write_pair(d: Path, key_name: str, pub_name: str) -> dict[str, str]:
    """A new Ed25519 pair as ``key_name`` (0600) and ``pub_name`` (0644); its manifest entry."""
    private = Ed25519PrivateKey.generate()
    _write_private(d / key_name, private.private_bytes(
        serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, serialization.NoEncryption()))
    public = private.public_key()
    (d / pub_name).write_bytes(public.public_bytes(serialization.Encoding.PEM,
                                                   serialization.PublicFormat.SubjectPublicKeyInfo))
    os.chmod(d / pub_name, 0o644)
    return {"file": pub_name, "sha256": fingerprint(public)}


def new_run(directory: str | os.PathLike) -> int:
    """Start a new run on the keys in ``directory``: a fresh random run id in ``run.id`` (replaced
    atomically; every node reads it at start, so the messages of earlier runs on the same keys never
    verify as this run's). A folder made before the recorder signed its status gets the recorder's keys."""
    d = Path(directory)
    if not (d / RECORDER_SIGN).exists():
        manifest_path = d / MANIFEST
        manifest = json.loads(manifest_path.read_text()) if manifest_path.is_file() else {"public_keys": {}}
        manifest["public_keys"]["recorder"] = _write_pair(d, RECORDER_SIGN, RECORDER_PUB)
        manifest_path.write_text(json.dumps(manifest, indent=2) + "\n")
    run_id = int.from_bytes(secrets.token_bytes(8), "little") or 1
    tmp = d / f".{RUN_FILE}.{os.getpid()}"
    tmp.write_text(f"{run_id:016x}\n")
    os.chmod(tmp, 0o644)
    os.replace(tmp, d / RUN_FILE)
    return run_id


def load_private(path: Path, what: str = "key_dir") -> Ed25519PrivateKey:
    try:
        key = serialization.load_pem_private_key(read_key_file(path, what, True), password=None)
    except (ValueError, TypeError) as exc:
        raise ConfigError(what, f"{path} is not a PEM private key without a password: {exc}") from exc
    if not isinstance(key, Ed25519PrivateKey):
        raise ConfigError(what, f"{path} is not an Ed25519 private key")
    return key


def load_public(path: Path, what: str = "key_dir") -> Ed25519PublicKey:
    try:
        key = serialization.load_pem_public_key(read_key_file(path, what, False))
    except ValueError as exc:
        raise ConfigError(what, f"{path} is not a PEM public key: {exc}") from exc
    if not isinstance(key, Ed25519PublicKey):
        raise ConfigError(what, f"{path} is not an Ed25519 public key")
    return key
