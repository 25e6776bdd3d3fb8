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
``EpisodeMetrics``        sim -> bag tools    HMAC-SHA256, the experience key  ``experience.key``
``Move`` of UAV m         agent m -> sim      HMAC-SHA256, UAV m's key         ``uav_<m>.key``
``Observation`` of UAV m  sim -> agent m      HMAC-SHA256, UAV m's key         ``uav_<m>.key``
UAV m's policy status     agent m -> sim,     Ed25519, agent m's key           ``uav_<m>.sign`` / ``.pub``
                          learner
learner status            learner -> sim      Ed25519, learner's key           ``learner.key`` / ``.pub``
recorder status           recorder -> sim     Ed25519, recorder's key          ``recorder.sign`` / ``.pub``
========================  =================  ===============================  ======================

The status messages (``std_msgs/UInt64MultiArray``, :mod:`qmacn_ros.interface.status`) carry the run id
and their signature as 1 + 8 more words (64 bytes, little-endian) after their data. Every signature is
bound to the run (``run.id`` of the key folder) and its sender's boot (:mod:`qmacn_ros.fleet.freshness`):
a message of another run is rejected here (``auth_other_run``), the order of this run's is the
receiver's to check (the stamp's boot id, which ``accept_*`` return).

UAV m's HMAC key is shared by agent m and the sim only: an agent can speak only for its own UAV, and
holds no key that lets it forge parameters or experiences (it has only the learner's public key). The
experience key is shared by the sim and the learner only (both on the ground host). The messages of
every step (moves, observations, experiences) use HMAC, a few microseconds each; Ed25519 (sign ~35 us,
verify ~100-170 us here) is kept for what must be verifiable without the power to sign: parameter
packets (every agent checks them, only the learner signs) and version claims.

What is signed is a canonical byte string of every field that changes behaviour, bound to the message
type, its episode, step and UAV or its version (:mod:`qmacn_ros.fleet.signing`). Nothing here imports
``rclpy``.

This module holds each node's guard (:class:`AgentAuth`, :class:`SimAuth`, :class:`LearnerAuth`) and
how it is made from a key folder; what is signed and the primitives are :mod:`qmacn_ros.fleet.signing`,
the key files :mod:`qmacn_ros.fleet.key_files`, ``qmacn-keys`` :mod:`qmacn_ros.tools.keys`. A rejection
is never an error: it is counted and logged at a rate limit (:mod:`qmacn_ros.fleet.guard`), the message
dropped.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey, Ed25519PublicKey

from qmacn_ros.fleet.guard import Guard
from qmacn_ros.fleet.key_files import (
    EXPERIENCE_KEY,
    LEARNER_KEY,
    LEARNER_PUB,
    RECORDER_PUB,
    RECORDER_SIGN,
    load_hmac_key,
    load_private,
    load_public,
    load_run_id,
    uav_key_name,
    uav_pub_name,
    uav_sign_name,
)
from qmacn_ros.fleet.signing import experience_bytes, move_bytes, observation_bytes, parameters_bytes
from qmacn_ros.interface.metrics_auth import sign_metrics
from qmacn_ros.schema import ConfigError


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

    def accept_parameters(self, msg: Any) -> int | None:
        """The learner's boot id if signed by the fleet's learner for this run, else None (rejected)."""
        return self._check_ed25519(self.learner_public, parameters_bytes, msg,
                                   f"parameters v{msg.version} of UAV {msg.uav_id}")

    def accept_observation(self, msg: Any) -> int | None:
        """The sim's boot id if signed by the sim for this run, else None (rejected)."""
        # always its own UAV's key: uav_id is signed, so another UAV's observation never verifies
        return self._check_hmac(self.uav_key, observation_bytes, msg,
                                f"observation ({msg.episode}, {msg.step}) of UAV {msg.uav_id}")

    def sign_move(self, msg: Any) -> Any:
        return self._sign_hmac(self.uav_key, move_bytes, msg)


class SimAuth(Guard):
    """The sim: verifies UAV m's moves with UAV m's key only, signs observations and experiences."""

    def __init__(self, uav_keys: list[bytes] | None, experience_key: bytes | None,
                 learner_public: Ed25519PublicKey | None = None,
                 uav_publics: list[Ed25519PublicKey] | None = None,
                 recorder_public: Ed25519PublicKey | None = None, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.uav_keys, self.experience_key = list(uav_keys or []), experience_key
        self.learner_public, self.uav_publics = learner_public, list(uav_publics or [])
        self.recorder_public = recorder_public

    def accept_status(self, kind: str, data: Any, uav_id: int = -1) -> list[int] | None:
        """A status message's words (trailer removed) or None when rejected: ``kind`` "AgentStatus"
        (UAV ``uav_id``'s key only), "LearnerStatus" (the learner's), "RecorderStatus" (the recorder's)."""
        if kind == "AgentStatus":
            publics = {uav_id: self.uav_publics[uav_id]} if 0 <= uav_id < len(self.uav_publics) else {}
            return self._check_words(publics, "agent", data, f"policy status of UAV {uav_id}")
        if kind == "LearnerStatus":
            return self._check_words({-1: self.learner_public}, "learner", data, "learner status")
        publics = {-1: self.recorder_public} if self.recorder_public is not None else {}
        return self._check_words(publics, "recorder", data, "recorder status")

    def accept_move(self, msg: Any) -> int | None:
        """Agent m's boot id if signed with UAV m's key for this run, else None (rejected)."""
        m = int(msg.uav_id)
        key = self.uav_keys[m] if 0 <= m < len(self.uav_keys) else None
        return self._check_hmac(key, move_bytes, msg, f"move of UAV {m} for ({msg.episode}, {msg.step})")

    def sign_observation(self, msg: Any) -> Any:
        m = int(msg.uav_id)
        return self._sign_hmac(self.uav_keys[m] if self.enabled else None, observation_bytes, msg)

    def sign_experience(self, msg: Any) -> Any:
        return self._sign_hmac(self.experience_key, experience_bytes, msg)

    def sign_metrics(self, msg: Any) -> Any:
        """An ``EpisodeMetrics`` signed with the experience key (:mod:`qmacn_ros.interface.metrics_auth`)."""
        return sign_metrics(msg, self.experience_key if self.enabled else None, self.stamp())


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

    def accept_experience(self, msg: Any) -> int | None:
        """The sim's boot id if signed with the experience key for this run, else None (rejected)."""
        return self._check_hmac(self.experience_key, experience_bytes, msg,
                                f"experience ({msg.episode}, {msg.step})")

    def sign_parameters(self, msg: Any) -> Any:
        return self._sign_ed25519(self.learner_private, parameters_bytes, msg)


class RecorderAuth(Guard):
    """The recorder: signs its status (the sim takes no unsigned one while it authenticates)."""

    def __init__(self, recorder_private: Ed25519PrivateKey | None, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.recorder_private = recorder_private

    def sign_status(self, words: Any) -> list[int]:
        return self._signed_words(self.recorder_private, "recorder", -1, words)


# ---------------------------------------------------------------------------- per node, from a key folder


def _key_dir(enabled: bool, key_dir: str, node: str) -> Path | None:
    if not enabled:
        return None
    if not key_dir:
        raise ConfigError(f"{node}.key_dir", "authentication is on: give the fleet's key folder "
                          "(`qmacn-keys DIR`), or switch it off with -p authenticate:=false")
    return Path(key_dir).expanduser()


def agent_auth(enabled: bool, key_dir: str, uav_id: int, **kwargs: Any) -> AgentAuth:
    """Agent m's guard from ``key_dir`` (needs ``learner.pub``, ``uav_<m>.key``, ``run.id``)."""
    d = _key_dir(enabled, key_dir, "agent")
    if d is None:
        return AgentAuth(uav_id, None, None, enabled=False, **kwargs)
    return AgentAuth(uav_id, load_public(d / LEARNER_PUB, "agent.key_dir"),
                     load_hmac_key(d / uav_key_name(uav_id), "agent.key_dir"),
                     load_private(d / uav_sign_name(uav_id), "agent.key_dir"),
                     run_id=load_run_id(d, "agent.key_dir"), **kwargs)


def sim_auth(enabled: bool, key_dir: str, n_uavs: int, **kwargs: Any) -> SimAuth:
    """The sim's guard (``experience.key``, ``learner.pub``, each ``uav_<m>.key`` and ``uav_<m>.pub``,
    ``recorder.pub``, ``run.id``)."""
    d = _key_dir(enabled, key_dir, "sim")
    if d is None:
        return SimAuth(None, None, enabled=False, **kwargs)
    what = "sim.key_dir"
    return SimAuth([load_hmac_key(d / uav_key_name(m), what) for m in range(n_uavs)],
                   load_hmac_key(d / EXPERIENCE_KEY, what), load_public(d / LEARNER_PUB, what),
                   [load_public(d / uav_pub_name(m), what) for m in range(n_uavs)],
                   _recorder_public(d, what), run_id=load_run_id(d, what), **kwargs)


def _recorder_public(d: Path, what: str) -> Ed25519PublicKey:
    if not (d / RECORDER_PUB).is_file():  # a key folder made before the recorder signed its status
        raise ConfigError(what, f"{d / RECORDER_PUB} not found: add it with `qmacn-keys {d} --new-run`")
    return load_public(d / RECORDER_PUB, what)


def learner_auth(enabled: bool, key_dir: str, n_uavs: int = 0, **kwargs: Any) -> LearnerAuth:
    """The learner's guard (``learner.key``, ``experience.key``, ``uav_<m>.pub`` for m < n_uavs)."""
    d = _key_dir(enabled, key_dir, "learner")
    if d is None:
        return LearnerAuth(None, None, enabled=False, **kwargs)
    what = "learner.key_dir"
    return LearnerAuth(load_private(d / LEARNER_KEY, what), load_hmac_key(d / EXPERIENCE_KEY, what),
                       [load_public(d / uav_pub_name(m), what) for m in range(n_uavs)],
                       run_id=load_run_id(d, what), **kwargs)


def recorder_auth(enabled: bool, key_dir: str, **kwargs: Any) -> RecorderAuth:
    """The recorder's guard (``recorder.sign``, ``run.id``)."""
    d = _key_dir(enabled, key_dir, "recorder")
    if d is None:
        return RecorderAuth(None, enabled=False, **kwargs)
    return RecorderAuth(load_private(d / RECORDER_SIGN, "recorder.key_dir"),
                        run_id=load_run_id(d, "recorder.key_dir"), **kwargs)
