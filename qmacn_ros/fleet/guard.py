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
from qmacn_ros.fleet.freshness import STAMP_BYTES, split, stamp
from qmacn_ros.fleet.signing import (
    ED25519_SIGNATURE_BYTES,
    HMAC_BYTES,
    SIGNATURE_WORDS,
    TRAILER_WORDS,
    ed25519_ok,
    hmac_ok,
    hmac_tag,
    status_bytes,
)
from qmacn_ros.interface.status import new_boot_id

Encode = Callable[[Any, bytes], bytes]  # a message and its stamp -> the bytes signed (fleet/signing.py)


class Reason(enum.StrEnum):
    """Why an authenticated message was rejected (the value is the drop-counter key)."""

    MISSING = "auth_missing_signature"   # no signature, or one of the wrong length
    BAD_SIGNATURE = "auth_bad_signature"  # does not verify under the expected key (forged or altered)
    UNKNOWN_SIGNER = "auth_unknown_signer"  # no key for the claimed sender (e.g. a UAV id out of range)
    OTHER_RUN = "auth_other_run"  # genuine, but of another run (a replay on reused keys)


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
    summary); a private one is made when it is None. ``run_id`` is the run this guard signs for and
    accepts (the key folder's ``run.id``), ``boot_id`` its node's (drawn when None), which it stamps on
    what it signs (:mod:`qmacn_ros.fleet.freshness`).
    """

    def __init__(self, enabled: bool = True, drops: DropCounter | None = None,
                 log: Callable[[str], None] | None = None, interval_s: float = 1.0,
                 clock: Callable[[], float] = time.monotonic, run_id: int = 0,
                 boot_id: int | None = None) -> None:
        self.enabled = bool(enabled)
        self.run_id = int(run_id)
        self.boot_id = new_boot_id() if boot_id is None else int(boot_id)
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

    def stamp(self) -> bytes:
        return stamp(self.run_id, self.boot_id)

    def _sign_hmac(self, key: bytes | None, encode: Encode, msg: Any) -> Any:
        """Set ``msg.signature`` to the stamp and the HMAC over the stamp and the fields (stamp only when
        off)."""
        fresh = self.stamp()
        msg.signature = fresh + hmac_tag(key, encode(msg, fresh)) if self.enabled else fresh
        return msg

    def _sign_ed25519(self, private: Ed25519PrivateKey | None, encode: Encode, msg: Any) -> Any:
        fresh = self.stamp()
        msg.signature = fresh + private.sign(encode(msg, fresh)) if self.enabled else fresh
        return msg

    def _unchecked_boot(self, signature: Any) -> int:
        """Authentication off: the sender's boot from its stamp (0 without one, e.g. an old bag's)."""
        parts = split(signature)
        return parts[1] if parts is not None else 0

    def _fresh(self, run_id: int, boot_id: int, what: str) -> int | None:
        if run_id != self.run_id:
            self.reject(Reason.OTHER_RUN, f"{what} of run {run_id:016x}")
            return None
        return boot_id

    def _check_hmac(self, key: bytes | None, encode: Encode, msg: Any, what: str) -> int | None:
        """The sender's boot id if ``msg`` carries this run's stamp and a valid HMAC under ``key``."""
        if self.enabled and key is None:
            return self.reject(Reason.UNKNOWN_SIGNER, what) or None
        return self._check(lambda data, tag: hmac_ok(key, data, tag), HMAC_BYTES, encode, msg, what)

    def _check_ed25519(self, public: Ed25519PublicKey, encode: Encode, msg: Any, what: str) -> int | None:
        """The sender's boot id if ``msg`` carries this run's stamp and ``public``'s signature."""
        return self._check(lambda data, sig: ed25519_ok(public, data, sig), ED25519_SIGNATURE_BYTES,
                           encode, msg, what)

    def _check(self, verify: Callable[[bytes, bytes], bool], size: int, encode: Encode, msg: Any,
               what: str) -> int | None:
        if not self.enabled:
            return self._unchecked_boot(msg.signature)
        parts = split(msg.signature)
        if parts is None or len(parts[2]) != size:
            return self.reject(Reason.MISSING, what) or None
        run_id, boot_id, tag = parts
        if not verify(encode(msg, bytes(msg.signature)[:STAMP_BYTES]), tag):
            return self.reject(Reason.BAD_SIGNATURE, what) or None
        return self._fresh(run_id, boot_id, what)

    def _signed_words(self, private: Ed25519PrivateKey | None, kind: str, uav_id: int,
                      words: Any) -> list[int]:
        """The status words, this run's id and the Ed25519 signature over both (8 words); the words
        unchanged when off."""
        words = [int(w) for w in words]
        if not self.enabled:
            return words
        sig = private.sign(status_bytes(kind, uav_id, self.run_id, words))
        return [*words, self.run_id, *struct.unpack(f"<{SIGNATURE_WORDS}Q", sig)]

    def _check_words(self, publics: dict[int, Ed25519PublicKey], kind: str, data: Any,
                     what: str) -> list[int] | None:
        """The status words without their trailer if one of ``publics`` (uav_id -> key) signed them for
        this run."""
        words = [int(w) for w in data]
        if not self.enabled:
            return words
        if len(words) < TRAILER_WORDS:
            self.reject(Reason.MISSING, what)
            return None
        body, run_id = words[:-TRAILER_WORDS], words[-TRAILER_WORDS]
        sig = struct.pack(f"<{SIGNATURE_WORDS}Q", *words[-SIGNATURE_WORDS:])
        for uav_id, public in publics.items():
            if ed25519_ok(public, status_bytes(kind, uav_id, run_id, body), sig):
                return body if self._fresh(run_id, 0, what) is not None else None
        self.reject(Reason.BAD_SIGNATURE if publics else Reason.UNKNOWN_SIGNER, what)
        return None
