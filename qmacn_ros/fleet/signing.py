"""What the fleet signs and the primitives that sign and check it (docs/fleet.md "Authentication").

What is signed is a canonical byte string of every field that changes behaviour (``*_bytes``:
a domain tag per message type, then each field little-endian, arrays and strings length-prefixed;
the header stamp is left out). Each starts with the message's *stamp* (run id and sender's boot id,
:mod:`qmacn_ros.fleet.freshness`), which also opens the signature field: a message is bound to its run
and its sender's boot. A move's tag and fields bind it to its episode, step and UAV, a parameter
packet's to its version and UAV, a status's words to its kind, UAV and run. The functions read the
fields from any object with the message's attribute names, so signer and verifier compute from the same
field values, and the tests use plain objects. HMAC-SHA256 is Python's ``hmac`` (OpenSSL), Ed25519 the
``cryptography`` library's.
"""

from __future__ import annotations

import hmac
import struct
from typing import Any

import numpy as np
from cryptography.exceptions import InvalidSignature
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PublicKey

ED25519_SIGNATURE_BYTES = 64
HMAC_BYTES = 32

# Domain-separation tags: a signature made for one message type never verifies as another.
TAG_PARAMETERS = b"qmacn/actor-parameters/2\0"
TAG_MOVE = b"qmacn/move/2\0"
TAG_OBSERVATION = b"qmacn/observation/2\0"
TAG_EXPERIENCE = b"qmacn/experience/2\0"
TAG_STATUS = b"qmacn/status/2\0"
SIGNATURE_WORDS = ED25519_SIGNATURE_BYTES // 8  # a signature as uint64 words of a status message
TRAILER_WORDS = 1 + SIGNATURE_WORDS  # a signed status ends with the run id, then the signature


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


def parameters_bytes(msg: Any, fresh: bytes) -> bytes:
    """What the learner signs of an ``ActorParameters``: version, UAV, architecture, values, layout, CRC,
    environment digest."""
    return b"".join((
        TAG_PARAMETERS, fresh, struct.pack("<QB", int(msg.version), int(msg.uav_id)), _str(msg.architecture),
        _f32s(msg.values), _u32(len(msg.names)), *(_str(n) for n in msg.names), _u8s(msg.ranks),
        _u32s(msg.shape_dims), _u32(msg.checksum), _str(msg.env_digest),
    ))


def move_bytes(msg: Any, fresh: bytes) -> bytes:
    """What agent m authenticates of a ``Move``: bound to episode, step and UAV, every field included."""
    return b"".join((
        TAG_MOVE, fresh, struct.pack("<IIBBQ", int(msg.episode), int(msg.step), int(msg.uav_id),
                                     int(msg.action), int(msg.policy_version)),
        _f32s(msg.action_probabilities), struct.pack("<B", bool(msg.explored)),
    ))


def observation_bytes(msg: Any, fresh: bytes) -> bytes:
    """What the sim authenticates of UAV m's ``Observation``."""
    return b"".join((
        TAG_OBSERVATION, fresh, struct.pack("<IIB", int(msg.episode), int(msg.step), int(msg.uav_id)),
        _f32s(msg.values), struct.pack("<BBf", bool(msg.alive), bool(msg.explore), float(msg.epsilon)),
        _str(msg.env_digest),
    ))


def experience_bytes(msg: Any, fresh: bytes) -> bytes:
    """What the sim signs of an ``Experience``."""
    return b"".join((
        TAG_EXPERIENCE, fresh,
        struct.pack("<IIII", int(msg.episode), int(msg.step), int(msg.num_uavs), int(msg.obs_dim)),
        _f32s(msg.state), _f32s(msg.observations), _u8s(msg.actions), struct.pack("<f", float(msg.reward)),
        _f32s(msg.next_state), _f32s(msg.next_observations),
        struct.pack("<BB", bool(msg.truncated), bool(msg.terminated)), _str(msg.env_digest),
    ))


def status_bytes(kind: str, uav_id: int, run_id: int, words: Any) -> bytes:
    """What is signed of a status message: its kind ("agent", "learner", "recorder"), the UAV (-1: none),
    the run, its words (the first is its sender's boot id)."""
    words = [int(w) for w in words]
    return b"".join((TAG_STATUS, _str(kind), struct.pack("<iQI", int(uav_id), int(run_id), len(words)),
                     struct.pack(f"<{len(words)}Q", *words)))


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
