"""Freshness of the fleet's messages: which run and which boot of its sender a message belongs to, and
that it is newer than what was taken from that sender before (docs/fleet.md "Threat model").

Every signed per-step message (``Observation``, ``Move``, ``Experience``) and parameter packet starts its
``signature`` field with a 16-byte *stamp*: the run id (``run.id`` of the key folder, renewed at every
fleet start: :func:`qmacn_ros.fleet.key_files.new_run`) and the sender's boot id
(:func:`qmacn_ros.interface.status.new_boot_id`), both little-endian uint64, then the HMAC tag or
Ed25519 signature, which covers the stamp too (:mod:`qmacn_ros.fleet.signing`). A status message's
signature words are preceded by the run id (its boot id is already its first word). With
authentication off the stamp is still sent (no tag), so the order checks below work the same.

* A message of another run is rejected by the guard (``auth_other_run``): the replay of an earlier run's
  genuine messages on reused keys.
* A per-step message is taken at most once per (run, episode, step, sender): its receiver keeps, per
  sender, the last accepted ``(boot, episode, step)`` and takes only a larger one
  (:class:`qmacn_ros.fleet.drops.StepOrder`; ``stale_step`` otherwise): the replay of this run's
  messages. A restarted sender has a larger boot id, so its messages are taken although its episode
  and step may start over.
* A status is taken only if it is not behind the last one taken from that sender (:class:`StatusOrder`;
  ``stale_status`` otherwise): the same boot with no smaller ``progress()``, or a newer boot.

Nothing here imports ``rclpy``.
"""

from __future__ import annotations

import struct
from collections.abc import Hashable
from typing import Any

STAMP_BYTES = 16
STALE_STATUS = "stale_status"  # a status behind the last one taken from its sender
_STAMP = struct.Struct("<QQ")


def stamp(run_id: int, boot_id: int) -> bytes:
    """The 16 bytes that open a signature field: run id, sender's boot id."""
    return _STAMP.pack(int(run_id), int(boot_id))


def split(signature: Any) -> tuple[int, int, bytes] | None:
    """``(run_id, boot_id, tag)`` of a signature field, or None when it is shorter than a stamp."""
    raw = bytes(signature)
    if len(raw) < STAMP_BYTES:
        return None
    run_id, boot_id = _STAMP.unpack_from(raw)
    return run_id, boot_id, raw[STAMP_BYTES:]


class StatusOrder:
    """Per sender, the last status taken: a status is fresh if its boot is newer, or the same boot with a
    ``progress`` tuple not smaller (statuses only move forward per boot identity)."""

    def __init__(self) -> None:
        self.last: dict[Hashable, tuple[int, tuple[int, ...]]] = {}

    def accepts(self, sender: Hashable, boot_id: int, progress: tuple[int, ...]) -> bool:
        """True (and remembered) when the status is not behind the last one taken from ``sender``."""
        key = (int(boot_id), tuple(int(p) for p in progress))
        last = self.last.get(sender)
        if last is not None and (key[0] < last[0] or (key[0] == last[0] and key[1] < last[1])):
            return False
        self.last[sender] = key
        return True
