"""Rejected authenticated messages: why (:class:`Reason`), counted and logged rate-limited (:class:`Guard`).

Rejections are never errors: a guard counts them per reason (into the node's
:class:`~qmacn_ros.fleet.drops.DropCounter`) and logs at most one line per ``interval_s`` (the lines say
how many were suppressed meanwhile); the message is then dropped. The node's guards are
:mod:`qmacn_ros.fleet.auth`'s subclasses.
"""

from __future__ import annotations

import enum
import struct
import time
from collections.abc import Callable
from typing import Any

from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey, Ed25519PublicKey

from qmacn_ros.fleet.drops import DropCounter
from qmacn_ros.fleet.signing import (
    ED25519_SIGNATURE_BYTES,
    HMAC_BYTES,
    SIGNATURE_WORDS,
    ed25519_ok,
    hmac_ok,
    status_bytes,
)


class Reason(enum.StrEnum):
    """Why an authenticated message was rejected (the value is the drop-counter key)."""

    MISSING = "auth_missing_signature"   # no signature, or one of the wrong length
    BAD_SIGNATURE = "auth_bad_signature"  # does not verify under the expected key (forged or altered)
    UNKNOWN_SIGNER = "auth_unknown_signer"  # no key for the claimed sender (e.g. a UAV id out of range)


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
