"""Signed episode metrics: what the sim authenticates of an ``EpisodeMetrics``, and how a reader checks it.

The sim signs each ``EpisodeMetrics`` like an ``Experience`` (:mod:`qmacn_ros.fleet.auth`): its
``signature`` field is the 16-byte stamp (run id, the sim's boot id; :mod:`qmacn_ros.fleet.freshness`)
and an HMAC-SHA256 under the experience key (held by the sim and the learner only) over a tag, the stamp
and every field but the header (:func:`metrics_bytes`). The bag tools check it with the key folder
(``qmacn-analyze --keys DIR``, ``qmacn-play --keys DIR``; :class:`MetricsCheck`): an unsigned, altered or
forged message, or one of another run, is then left out and reported. This module sits in the contract
layer because ``qmacn_ros.bag`` may not import ``qmacn_ros.fleet``. Nothing here imports ``rclpy``.
"""

from __future__ import annotations

import hmac
import struct
from pathlib import Path
from typing import Any

import numpy as np

from qmacn_ros.interface.key_folder import EXPERIENCE_KEY, load_hmac_key, load_run_id

TAG_METRICS = b"qmacn/episode-metrics/1\0"
_STAMP = struct.Struct("<QQ")  # run id, sender's boot id (qmacn_ros.fleet.freshness.stamp)
_TAG_BYTES = 32  # HMAC-SHA256


def _f64s(values: Any) -> bytes:
    raw = np.ascontiguousarray(np.asarray(values, dtype=np.float64), dtype="<f8").tobytes()
    return struct.pack("<I", len(raw) // 8) + raw


def metrics_bytes(msg: Any, fresh: bytes) -> bytes:
    """What the sim authenticates of an ``EpisodeMetrics``: ``fresh`` (the stamp), then every field but
    the header, little-endian, arrays and the mode length-prefixed."""
    mode = str(msg.mode).encode("utf-8")
    return b"".join((
        TAG_METRICS, bytes(fresh), struct.pack("<II", int(msg.episode), len(mode)), mode,
        struct.pack("<Idddd", int(msg.steps), float(msg.total_reward), float(msg.mean_support_rate),
                    float(msg.mean_total_qos), float(msg.mean_overlap)),
        _f64s(msg.energy_consumed_j), _f64s(msg.final_residual_j),
        struct.pack("<dIfQ", float(msg.mean_residual_j), int(msg.move_timeouts), float(msg.epsilon),
                    int(msg.policy_version)),
    ))


def sign_metrics(msg: Any, key: bytes, fresh: bytes) -> Any:
    """Set ``msg.signature`` to ``fresh`` and the HMAC under ``key``; ``fresh`` only when ``key`` is None
    (authentication off)."""
    tag = hmac.digest(key, metrics_bytes(msg, fresh), "sha256") if key is not None else b""
    msg.signature = bytes(fresh) + tag
    return msg


class MetricsCheck:
    """Checks recorded ``EpisodeMetrics`` against a key folder's experience key and run id."""

    def __init__(self, key: bytes, run_id: int) -> None:
        self.key, self.run_id = key, int(run_id)

    @classmethod
    def from_folder(cls, key_dir: str | Path) -> MetricsCheck:
        """From ``key_dir``'s ``experience.key`` and ``run.id`` (a ConfigError names a missing file)."""
        d = Path(key_dir).expanduser()
        return cls(load_hmac_key(d / EXPERIENCE_KEY, "--keys"), load_run_id(d, "--keys"))

    def why_not(self, msg: Any) -> str | None:
        """None when ``msg`` was signed by this run's sim, else why it is not trusted."""
        raw = bytes(getattr(msg, "signature", b""))  # bags recorded before the metrics were signed: none
        if len(raw) != _STAMP.size + _TAG_BYTES:
            return "unsigned"
        want = hmac.digest(self.key, metrics_bytes(msg, raw[:_STAMP.size]), "sha256")
        if not hmac.compare_digest(want, raw[_STAMP.size:]):
            return "bad signature"
        run_id = _STAMP.unpack_from(raw)[0]
        return None if run_id == self.run_id else f"of another run ({run_id:016x})"
