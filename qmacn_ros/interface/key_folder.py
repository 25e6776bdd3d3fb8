"""Reading a fleet's key folder: the run id and the HMAC keys (mode-checked), for every layer.

What ``qmacn-keys`` writes and which node holds which key: :mod:`qmacn_ros.fleet.key_files` and
:mod:`qmacn_ros.fleet.auth`. These readers live here so that the bag tools (``qmacn-analyze --keys``,
which may not import ``fleet``) check the sim's signed episode metrics with the same files.
"""

from __future__ import annotations

from pathlib import Path

from qmacn_ros.schema import ConfigError

HMAC_KEY_BYTES = 32
EXPERIENCE_KEY = "experience.key"  # HMAC, shared by the sim and the learner
RUN_FILE = "run.id"  # this run's identity (hex, not secret): renewed at every fleet start


def load_run_id(directory: Path, what: str = "key_dir") -> int:
    """The run id of ``directory/run.id`` (a ConfigError names the fix when it is missing or bad)."""
    path = Path(directory) / RUN_FILE
    if not path.is_file():
        raise ConfigError(what, f"{path} not found: start a run with `qmacn-keys {directory} --new-run`")
    try:
        run_id = int(path.read_text().strip(), 16)
    except ValueError:
        run_id = 0
    if not 0 < run_id < 2**64:
        raise ConfigError(what, f"{path} does not hold a run id (16 hex digits)")
    return run_id


def read_key_file(path: Path, what: str, private: bool) -> bytes:
    """The bytes of a key file; a private one must not be accessible by others."""
    if not path.is_file():
        raise ConfigError(what, f"key file {path} not found (make a fleet's keys with `qmacn-keys DIR`)")
    if private and path.stat().st_mode & 0o077:
        raise ConfigError(what, f"private key {path} is accessible by others (mode "
                                f"{path.stat().st_mode & 0o777:#o}); chmod 600 it")
    return path.read_bytes()


def load_hmac_key(path: Path, what: str = "key_dir") -> bytes:
    text = read_key_file(path, what, True).decode("ascii", "replace").strip()
    try:
        key = bytes.fromhex(text)
    except ValueError:
        key = b""
    if len(key) != HMAC_KEY_BYTES:
        raise ConfigError(what, f"{path} does not hold a {HMAC_KEY_BYTES}-byte hex HMAC key")
    return key
