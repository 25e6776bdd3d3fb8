"""Reading ``(episode, step)`` straight from a raw CDR message, without deserializing it.

Every per-step fleet message (``UavState``, ``UserStates``, ``Observation``, ``Move``, ``Experience``)
starts with ``std_msgs/Header header`` followed by ``uint32 episode`` and ``uint32 step``. The recorder
reads those two numbers of each ``UserStates`` it writes (a few bytes, no decoding) to tell the sim how
far it has written (backpressure, docs/recording.md "Lossless recording").
"""

from __future__ import annotations

import struct


def header_episode_step(data: bytes | memoryview) -> tuple[int, int]:
    """``(episode, step)`` of a CDR-serialized message that starts with a Header, episode, step.

    Layout after the 4-byte encapsulation header: ``int32 sec, uint32 nanosec, uint32 len,
    frame_id (len bytes with its NUL)``, padding to 4, ``uint32 episode, uint32 step``. Raises
    ValueError when the bytes are too short or not CDR.
    """
    if len(data) < 16 or data[0] != 0 or data[1] not in (0, 1):
        raise ValueError("not a CDR message")
    endian = "<" if data[1] == 1 else ">"
    (length,) = struct.unpack_from(endian + "I", data, 12)
    pos = 12 + length  # after the frame id, relative to the payload start (offset 4)
    pos = (pos + 3) & ~3
    if 4 + pos + 8 > len(data):
        raise ValueError("message too short for a header, episode and step")
    episode, step = struct.unpack_from(endian + "II", data, 4 + pos)
    return int(episode), int(step)
