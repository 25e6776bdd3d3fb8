"""Only the fleet's own nodes in control: signed parameters, moves, observations and experiences.

The PyPI build of Fast DDS has DDS Security compiled out (no SROS2), so any process on the ROS
domain can publish on the fleet's topics. This module authenticates the messages that steer the
fleet, with standard primitives of the ``cryptography`` library (Ed25519) and Python's ``hmac``
(HMAC-SHA256, OpenSSL underneath); nothing here is home-made cryptography. docs/fleet.md "Threat
model" says what it protects against and what stays open.

========================  =================  ===============================  ======================
message                   from -> to          authenticated by                 key file(s)
========================  =================  ===============================  ======================
``ActorParameters``       learner -> agents   Ed25519, learner's key           ``learner.key`` / ``.pub``
``Experience``            sim -> learner      HMAC-SHA256, the experience key  ``experience.key``
``Move`` of UAV m         agent m -> sim      HMAC-SHA256, UAV m's key         ``uav_<m>.key``
``Observation`` of UAV m  sim -> agent m      HMAC-SHA256, UAV m's key         ``uav_<m>.key``
UAV m's policy status     agent m -> sim,     Ed25519, agent m's key           ``uav_<m>.sign`` / ``.pub``
                          learner
learner status            learner -> sim      Ed25519, learner's key           ``learner.key`` / ``.pub``
========================  =================  ===============================  ======================

The status messages (``std_msgs/UInt64MultiArray``, :mod:`qmacn_ros.interface.status`) carry their
signature as 8 more words (64 bytes, little-endian) after their data. The recorder's status is not
authenticated (the recorder holds no key): a forged one can delay the start or the backpressure, which
decides what the bag holds, never what the fleet does.

UAV m's HMAC key is shared by agent m and the sim only: an agent can speak only for its own UAV, and
holds no key that lets it forge parameters or experiences (it has only the learner's public key). The
experience key is shared by the sim and the learner only (both on the ground host). The messages of
every step (moves, observations, experiences) use HMAC, a few microseconds each; Ed25519 (sign ~35 us,
verify ~100-170 us here) is kept for what must be verifiable without the power to sign: parameter
packets (every agent checks them, only the learner signs) and version claims.

What is signed is a canonical byte string of every field that changes behaviour (``*_bytes``:
a domain tag per message type, then each field little-endian, arrays and strings length-prefixed;
the header stamp is left out). A move's tag and fields bind it to its episode, step and UAV, a
parameter packet's to its version and UAV. The functions read the fields from any object with the
message's attribute names, so signer and verifier compute from the same field values, and the tests
use plain objects. Nothing here imports ``rclpy``.

Rejections are never errors: :class:`Guard` counts them per :class:`Reason` (into the node's
:class:`~qmacn_ros.fleet.drops.DropCounter`) and logs at most one line per ``interval_s`` (the
lines say how many were suppressed meanwhile); the message is then dropped.
"""

from __future__ import annotations

import enum
import hashlib
import hmac
import json
import os
import secrets
import struct
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np
from cryptography.exceptions import InvalidSignature
from cryptography.hazmat.primitives import serialization
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey, Ed25519PublicKey

from qmacn_ros.fleet.drops import DropCounter
from qmacn_ros.schema import ConfigError

ED25519_SIGNATURE_BYTES = 64
HMAC_BYTES = 32
HMAC_KEY_BYTES = 32

# Domain-separation tags: a signature made for one message type never verifies as another.
TAG_PARAMETERS = b"qmacn/actor-parameters/1\0"
TAG_MOVE = b"qmacn/move/1\0"
TAG_OBSERVATION = b"qmacn/observation/1\0"
TAG_EXPERIENCE = b"qmacn/experience/1\0"
TAG_STATUS = b"qmacn/status/1\0"
SIGNATURE_WORDS = ED25519_SIGNATURE_BYTES // 8  # a signature as uint64 words of a status message

LEARNER_KEY = "learner.key"
LEARNER_PUB = "learner.pub"
EXPERIENCE_KEY = "experience.key"  # HMAC, shared by the sim and the learner
MANIFEST = "fleet.json"


def uav_key_name(m: int) -> str:
    """File name of UAV m's HMAC key (shared by agent m and the sim)."""
    return f"uav_{int(m)}.key"


def uav_sign_name(m: int) -> str:
    """File name of agent m's Ed25519 private key (its status messages); ``uav_<m>.pub`` is the public one."""
    return f"uav_{int(m)}.sign"


def uav_pub_name(m: int) -> str:
    return f"uav_{int(m)}.pub"


class Reason(enum.StrEnum):
    """Why an authenticated message was rejected (the value is the drop-counter key)."""

    MISSING = "auth_missing_signature"   # no signature, or one of the wrong length
    BAD_SIGNATURE = "auth_bad_signature"  # does not verify under the expected key (forged or altered)
    UNKNOWN_SIGNER = "auth_unknown_signer"  # no key for the claimed sender (e.g. a UAV id out of range)


# ---------------------------------------------------------------------------- canonical bytes


def _u32(n: int) -> bytes:
    return struct.pack("<I", int(n))


def _str(s: str) -> bytes:
    raw = str(s).encode("utf-8")
    return _u32(len(raw)) + raw


def _f32s(values: Any) -> bytes:
    raw = np.ascontiguousarray(np.asarray(values, dtype=np.float32), dtype="<f4").tobytes()
    return _u32(len(raw) // 4) + raw


def _u8s(values: Any) -> bytes:
    if isinstance(values, (bytes, bytearray, memoryview)):
        raw = bytes(values)
    else:
        raw = np.asarray(values, dtype=np.uint8).reshape(-1).tobytes() if len(values) else b""
    return _u32(len(raw)) + raw


def _u32s(values: Any) -> bytes:
    raw = np.asarray(values, dtype="<u4").reshape(-1).tobytes() if len(values) else b""
    return _u32(len(raw) // 4) + raw


def parameters_bytes(msg: Any) -> bytes:
    """What the learner signs of an ``ActorParameters``: version, UAV, architecture, values, layout, CRC,
    profile digest."""
    return b"".join((
        TAG_PARAMETERS, struct.pack("<QB", int(msg.version), int(msg.uav_id)), _str(msg.architecture),
        _f32s(msg.values), _u32(len(msg.names)), *(_str(n) for n in msg.names), _u8s(msg.ranks),
        _u32s(msg.shape_dims), _u32(msg.checksum), _str(msg.profile_digest),
    ))


def move_bytes(msg: Any) -> bytes:
    """What agent m authenticates of a ``Move``: bound to episode, step and UAV, every field included."""
    return b"".join((
        TAG_MOVE, struct.pack("<IIBBQ", int(msg.episode), int(msg.step), int(msg.uav_id), int(msg.action),
                              int(msg.policy_version)),
        _f32s(msg.action_probabilities), struct.pack("<B", bool(msg.explored)),
    ))


def observation_bytes(msg: Any) -> bytes:
    """What the sim authenticates of UAV m's ``Observation``."""
    return b"".join((
        TAG_OBSERVATION, struct.pack("<IIB", int(msg.episode), int(msg.step), int(msg.uav_id)),
        _f32s(msg.values), struct.pack("<BBf", bool(msg.alive), bool(msg.explore), float(msg.epsilon)),
        _str(msg.profile_digest),
    ))


def experience_bytes(msg: Any) -> bytes:
    """What the sim signs of an ``Experience``."""
    return b"".join((
        TAG_EXPERIENCE,
        struct.pack("<IIII", int(msg.episode), int(msg.step), int(msg.num_uavs), int(msg.obs_dim)),
        _f32s(msg.state), _f32s(msg.observations), _u8s(msg.actions), struct.pack("<f", float(msg.reward)),
        _f32s(msg.next_state), _f32s(msg.next_observations),
        struct.pack("<BB", bool(msg.done), bool(msg.terminal)), _str(msg.profile_digest),
    ))


def status_bytes(kind: str, uav_id: int, words: Any) -> bytes:
    """What is signed of a status message: its kind ("agent", "learner"), the UAV (-1: none), its words."""
    words = [int(w) for w in words]
    return b"".join((TAG_STATUS, _str(kind), struct.pack("<iI", int(uav_id), len(words)),
                     struct.pack(f"<{len(words)}Q", *words)))


# ---------------------------------------------------------------------------- primitives


def hmac_tag(key: bytes, data: bytes) -> bytes:
    """HMAC-SHA256 of ``data`` (Python's hmac, OpenSSL's one-shot HMAC)."""
    return hmac.digest(key, data, "sha256")


def hmac_ok(key: bytes, data: bytes, tag: bytes) -> bool:
    return len(tag) == HMAC_BYTES and hmac.compare_digest(hmac_tag(key, data), tag)


def ed25519_ok(public: Ed25519PublicKey, data: bytes, signature: bytes) -> bool:
    if len(signature) != ED25519_SIGNATURE_BYTES:
        return False
    try:
        public.verify(signature, data)
    except InvalidSignature:
        return False
    return True


def public_raw(public: Ed25519PublicKey) -> bytes:
    return public.public_bytes(serialization.Encoding.Raw, serialization.PublicFormat.Raw)


def fingerprint(public: Ed25519PublicKey) -> str:
    """SHA-256 of the raw public key, hex (what ``fleet.json`` lists)."""
    return hashlib.sha256(public_raw(public)).hexdigest()


# ---------------------------------------------------------------------------- key files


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
    names = [LEARNER_KEY, LEARNER_PUB, EXPERIENCE_KEY, MANIFEST]
    names += [f(m) for m in range(n_uavs) for f in (uav_key_name, uav_sign_name, uav_pub_name)]
    present = [n for n in names if (d / n).exists()]
    if present and not force:
        raise FileExistsError(f"{d} already holds keys ({', '.join(present)}); use --force to replace them")
    for n in present:
        (d / n).unlink()
    manifest: dict[str, Any] = {"format": 1, "n_uavs": int(n_uavs), "public_keys": {}}
    roles = [("learner", LEARNER_KEY, LEARNER_PUB)]
    roles += [(f"uav_{m}", uav_sign_name(m), uav_pub_name(m)) for m in range(n_uavs)]
    for role, key_name, pub_name in roles:
        private = Ed25519PrivateKey.generate()
        _write_private(d / key_name, private.private_bytes(
            serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, serialization.NoEncryption()))
        public = private.public_key()
        (d / pub_name).write_bytes(public.public_bytes(serialization.Encoding.PEM,
                                                       serialization.PublicFormat.SubjectPublicKeyInfo))
        os.chmod(d / pub_name, 0o644)
        manifest["public_keys"][role] = {"file": pub_name, "sha256": fingerprint(public)}
    for name in [EXPERIENCE_KEY] + [uav_key_name(m) for m in range(n_uavs)]:
        _write_private(d / name, (secrets.token_bytes(HMAC_KEY_BYTES).hex() + "\n").encode())
    (d / MANIFEST).write_text(json.dumps(manifest, indent=2) + "\n")
    return manifest


def _read(path: Path, what: str, private: bool) -> bytes:
    if not path.is_file():
        raise ConfigError(what, f"key file {path} not found (make a fleet's keys with `qmacn-keys DIR`)")
    if private and path.stat().st_mode & 0o077:
        raise ConfigError(what, f"private key {path} is accessible by others (mode "
                                f"{path.stat().st_mode & 0o777:#o}); chmod 600 it")
    return path.read_bytes()


def load_private(path: Path, what: str = "key_dir") -> Ed25519PrivateKey:
    try:
        key = serialization.load_pem_private_key(_read(path, what, True), password=None)
    except (ValueError, TypeError) as exc:
        raise ConfigError(what, f"{path} is not a PEM private key without a password: {exc}") from exc
    if not isinstance(key, Ed25519PrivateKey):
        raise ConfigError(what, f"{path} is not an Ed25519 private key")
    return key


def load_public(path: Path, what: str = "key_dir") -> Ed25519PublicKey:
    try:
        key = serialization.load_pem_public_key(_read(path, what, False))
    except ValueError as exc:
        raise ConfigError(what, f"{path} is not a PEM public key: {exc}") from exc
    if not isinstance(key, Ed25519PublicKey):
        raise ConfigError(what, f"{path} is not an Ed25519 public key")
    return key


def load_hmac_key(path: Path, what: str = "key_dir") -> bytes:
    text = _read(path, what, True).decode("ascii", "replace").strip()
    try:
        key = bytes.fromhex(text)
    except ValueError:
        key = b""
    if len(key) != HMAC_KEY_BYTES:
        raise ConfigError(what, f"{path} does not hold a {HMAC_KEY_BYTES}-byte hex HMAC key")
    return key


# ---------------------------------------------------------------------------- rejections


class RateLimitedLog:
    """Calls ``log(line)`` at most once per ``interval_s``; a line says how many were suppressed before it."""

    def __init__(self, log: Callable[[str], None] | None, interval_s: float = 1.0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.log, self.interval_s, self.clock = log, float(interval_s), clock
        self._last: float | None = None
        self.suppressed = 0

    def __call__(self, line: str) -> bool:
        """Log ``line`` unless one was logged less than ``interval_s`` ago; True when it was logged."""
        now = self.clock()
        if self._last is not None and now - self._last < self.interval_s:
            self.suppressed += 1
            return False
        self._last = now
        if self.suppressed:
            line = f"{line} (+{self.suppressed} more rejections not logged)"
            self.suppressed = 0
        if self.log is not None:
            self.log(line)
        return True


class Guard:
    """Counts rejections per reason and logs them at a rate limit; ``enabled`` False accepts everything.

    ``drops`` is the node's drop counter (rejections then appear with its other drops, e.g. in the sim's
    summary); a private one is made when it is None.
    """

    def __init__(self, enabled: bool = True, drops: DropCounter | None = None,
                 log: Callable[[str], None] | None = None, interval_s: float = 1.0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.enabled = bool(enabled)
        self.drops = drops if drops is not None else DropCounter()
        self.rejected = DropCounter()  # only what this guard rejected
        self._log = RateLimitedLog(log, interval_s, clock)

    def reject(self, reason: Reason, what: str) -> bool:
        """Count and (rate-limited) log one rejection; always False (the caller drops the message)."""
        self.drops.add(reason.value)
        n = self.rejected.add(reason.value)
        self._log(f"rejected {what}: {reason.value} ({n} so far)")
        return False

    def counts(self) -> dict[str, int]:
        return self.rejected.as_dict()

    def _check_hmac(self, key: bytes | None, data: bytes, tag: Any, what: str) -> bool:
        tag = bytes(tag)
        if key is None:
            return self.reject(Reason.UNKNOWN_SIGNER, what)
        if len(tag) != HMAC_BYTES:
            return self.reject(Reason.MISSING, what)
        if not hmac_ok(key, data, tag):
            return self.reject(Reason.BAD_SIGNATURE, what)
        return True

    def _signed_words(self, private: Ed25519PrivateKey | None, kind: str, uav_id: int,
                      words: Any) -> list[int]:
        words = [int(w) for w in words]
        if not self.enabled:
            return words
        sig = private.sign(status_bytes(kind, uav_id, words))
        return words + list(struct.unpack(f"<{SIGNATURE_WORDS}Q", sig))

    def _check_words(self, publics: dict[int, Ed25519PublicKey], kind: str, data: Any,
                     what: str) -> list[int] | None:
        """The status words without their signature if one of ``publics`` (uav_id -> key) signed them."""
        words = [int(w) for w in data]
        if not self.enabled:
            return words
        if len(words) < SIGNATURE_WORDS:
            self.reject(Reason.MISSING, what)
            return None
        body = words[:-SIGNATURE_WORDS]
        sig = struct.pack(f"<{SIGNATURE_WORDS}Q", *words[-SIGNATURE_WORDS:])
        for uav_id, public in publics.items():
            if ed25519_ok(public, status_bytes(kind, uav_id, body), sig):
                return body
        self.reject(Reason.BAD_SIGNATURE if publics else Reason.UNKNOWN_SIGNER, what)
        return None

    def _check_ed25519(self, public: Ed25519PublicKey, data: bytes, signature: Any, what: str) -> bool:
        signature = bytes(signature)
        if len(signature) != ED25519_SIGNATURE_BYTES:
            return self.reject(Reason.MISSING, what)
        if not ed25519_ok(public, data, signature):
            return self.reject(Reason.BAD_SIGNATURE, what)
        return True


class AgentAuth(Guard):
    """Agent m: verifies parameters (learner's public key) and its observations, signs its moves."""

    def __init__(self, uav_id: int, learner_public: Ed25519PublicKey | None, uav_key: bytes | None,
                 agent_private: Ed25519PrivateKey | None = None, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.uav_id, self.learner_public, self.uav_key = int(uav_id), learner_public, uav_key
        self.agent_private = agent_private

    def sign_status(self, words: Any) -> list[int]:
        """Its policy status words followed by its Ed25519 signature (8 words); unchanged when off."""
        return self._signed_words(self.agent_private, "agent", self.uav_id, words)

    def accept_parameters(self, msg: Any) -> bool:
        if not self.enabled:
            return True
        return self._check_ed25519(self.learner_public, parameters_bytes(msg), msg.signature,
                                   f"parameters v{msg.version} of UAV {msg.uav_id}")

    def accept_observation(self, msg: Any) -> bool:
        if not self.enabled:
            return True
        # always its own UAV's key: uav_id is signed, so another UAV's observation never verifies
        return self._check_hmac(self.uav_key, observation_bytes(msg), msg.signature,
                                f"observation ({msg.episode}, {msg.step}) of UAV {msg.uav_id}")

    def sign_move(self, msg: Any) -> Any:
        msg.signature = hmac_tag(self.uav_key, move_bytes(msg)) if self.enabled else b""
        return msg


class SimAuth(Guard):
    """The sim: verifies UAV m's moves with UAV m's key only, signs observations and experiences."""

    def __init__(self, uav_keys: list[bytes] | None, experience_key: bytes | None,
                 learner_public: Ed25519PublicKey | None = None,
                 uav_publics: list[Ed25519PublicKey] | None = None, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.uav_keys, self.experience_key = list(uav_keys or []), experience_key
        self.learner_public, self.uav_publics = learner_public, list(uav_publics or [])

    def accept_status(self, kind: str, data: Any, uav_id: int = -1) -> list[int] | None:
        """A status message's words (signature removed) or None when rejected: ``kind`` "AgentStatus"
        (UAV ``uav_id``'s key only), "LearnerStatus" (the learner's); any other kind is not signed."""
        if kind == "AgentStatus":
            publics = {uav_id: self.uav_publics[uav_id]} if 0 <= uav_id < len(self.uav_publics) else {}
            return self._check_words(publics, "agent", data, f"policy status of UAV {uav_id}")
        if kind == "LearnerStatus":
            return self._check_words({-1: self.learner_public}, "learner", data, "learner status")
        return [int(w) for w in data]

    def accept_move(self, msg: Any) -> bool:
        if not self.enabled:
            return True
        m = int(msg.uav_id)
        key = self.uav_keys[m] if 0 <= m < len(self.uav_keys) else None
        return self._check_hmac(key, move_bytes(msg), msg.signature,
                                f"move of UAV {m} for ({msg.episode}, {msg.step})")

    def sign_observation(self, msg: Any) -> Any:
        m = int(msg.uav_id)
        msg.signature = hmac_tag(self.uav_keys[m], observation_bytes(msg)) if self.enabled else b""
        return msg

    def sign_experience(self, msg: Any) -> Any:
        msg.signature = hmac_tag(self.experience_key, experience_bytes(msg)) if self.enabled else b""
        return msg


class LearnerAuth(Guard):
    """The learner: signs parameter packets, accepts experiences only under the sim's key."""

    def __init__(self, learner_private: Ed25519PrivateKey | None, experience_key: bytes | None,
                 uav_publics: list[Ed25519PublicKey] | None = None, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.learner_private, self.experience_key = learner_private, experience_key
        self.uav_publics = list(uav_publics or [])

    def sign_status(self, words: Any) -> list[int]:
        """The learner status words followed by its Ed25519 signature (8 words); unchanged when off."""
        return self._signed_words(self.learner_private, "learner", -1, words)

    def accept_agent_status(self, data: Any, uav_id: int | None = None) -> list[int] | None:
        """An agent's status words if signed by that agent (any agent when ``uav_id`` is None)."""
        publics = dict(enumerate(self.uav_publics))
        if uav_id is not None:
            publics = {uav_id: publics[uav_id]} if uav_id in publics else {}
        return self._check_words(publics, "agent", data, "agent status")

    def accept_experience(self, msg: Any) -> bool:
        if not self.enabled:
            return True
        return self._check_hmac(self.experience_key, experience_bytes(msg), msg.signature,
                                   f"experience ({msg.episode}, {msg.step})")

    def sign_parameters(self, msg: Any) -> Any:
        msg.signature = self.learner_private.sign(parameters_bytes(msg)) if self.enabled else b""
        return msg


# ---------------------------------------------------------------------------- per node, from a key folder


def _key_dir(enabled: bool, key_dir: str, node: str) -> Path | None:
    if not enabled:
        return None
    if not key_dir:
        raise ConfigError(f"{node}.key_dir", "authentication is on: give the fleet's key folder "
                          "(`qmacn-keys DIR`), or switch it off with -p authenticate:=false")
    return Path(key_dir).expanduser()


def agent_auth(enabled: bool, key_dir: str, uav_id: int, **kwargs: Any) -> AgentAuth:
    """Agent m's guard from ``key_dir`` (needs ``learner.pub`` and ``uav_<m>.key``)."""
    d = _key_dir(enabled, key_dir, "agent")
    if d is None:
        return AgentAuth(uav_id, None, None, enabled=False, **kwargs)
    return AgentAuth(uav_id, load_public(d / LEARNER_PUB, "agent.key_dir"),
                     load_hmac_key(d / uav_key_name(uav_id), "agent.key_dir"),
                     load_private(d / uav_sign_name(uav_id), "agent.key_dir"), **kwargs)


def sim_auth(enabled: bool, key_dir: str, n_uavs: int, **kwargs: Any) -> SimAuth:
    """The sim's guard (``experience.key``, ``learner.pub``, each ``uav_<m>.key`` and ``uav_<m>.pub``)."""
    d = _key_dir(enabled, key_dir, "sim")
    if d is None:
        return SimAuth(None, None, enabled=False, **kwargs)
    return SimAuth([load_hmac_key(d / uav_key_name(m), "sim.key_dir") for m in range(n_uavs)],
                   load_hmac_key(d / EXPERIENCE_KEY, "sim.key_dir"),
                   load_public(d / LEARNER_PUB, "sim.key_dir"),
                   [load_public(d / uav_pub_name(m), "sim.key_dir") for m in range(n_uavs)], **kwargs)


def learner_auth(enabled: bool, key_dir: str, n_uavs: int = 0, **kwargs: Any) -> LearnerAuth:
    """The learner's guard (``learner.key``, ``experience.key``, ``uav_<m>.pub`` for m < n_uavs)."""
    d = _key_dir(enabled, key_dir, "learner")
    if d is None:
        return LearnerAuth(None, None, enabled=False, **kwargs)
    what = "learner.key_dir"
    return LearnerAuth(load_private(d / LEARNER_KEY, what), load_hmac_key(d / EXPERIENCE_KEY, what),
                       [load_public(d / uav_pub_name(m), what) for m in range(n_uavs)], **kwargs)


# ---------------------------------------------------------------------------- qmacn-keys


def main(argv: Iterable[str] | None = None) -> int:
    """``qmacn-keys DIR [--uavs M] [--force]``: make a fleet's keys (docs/fleet.md "Authentication")."""
    import argparse

    parser = argparse.ArgumentParser(prog="qmacn-keys", description=(
        "Make a fleet's keys in DIR: learner.key/.pub (Ed25519, PEM), experience.key (HMAC-SHA256, hex, "
        "shared by the sim and the learner); per UAV, uav_<m>.key "
        "(HMAC-SHA256, hex, shared by agent m and the sim) and uav_<m>.sign/.pub (Ed25519, agent m's "
        "status); fleet.json (public-key fingerprints). Private files mode 0600."))
    parser.add_argument("dir", help="folder to write the keys into (created, mode 0700)")
    parser.add_argument("--uavs", type=int, default=None,
                        help="number of UAVs (default: the profile's)")
    parser.add_argument("--profile", default="", help="profile to take the number of UAVs from "
                                                      "(default: the embedded default profile)")
    parser.add_argument("--force", action="store_true", help="replace keys already in DIR")
    args = parser.parse_args(None if argv is None else list(argv))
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
