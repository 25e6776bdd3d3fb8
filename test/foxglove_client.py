"""A minimal Foxglove WebSocket client for the tests (no rclpy): what the Foxglove app does to show a topic.

It connects offering the subprotocol ``foxglove.sdk.v1``, collects the ``advertise`` messages, subscribes
to the wanted channels and collects the binary message frames (opcode 0x01, uint32 subscription id,
uint64 timestamp in ns, payload; little endian), per topic.
"""

from __future__ import annotations

import asyncio
import json
import struct
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import websockets

SUBPROTOCOL = "foxglove.sdk.v1"
MESSAGE_DATA = 0x01
UNKNOWN_CHANNEL = "Unknown channel ID"
_FRAME = struct.Struct("<BIQ")


@dataclass
class Received:
    """What the client saw: the advertised channels by topic, and (timestamp ns, payload) per topic."""

    channels: dict[str, dict] = field(default_factory=dict)
    messages: dict[str, list[tuple[int, bytes]]] = field(default_factory=dict)


def parse_frame(frame: bytes) -> tuple[int, int, bytes]:
    """(subscription id, timestamp ns, payload) of a message-data frame; ValueError for another opcode."""
    opcode, subscription, timestamp = _FRAME.unpack_from(frame)
    if opcode != MESSAGE_DATA:
        raise ValueError(f"opcode {opcode:#x} is not message data")
    return subscription, timestamp, frame[_FRAME.size:]


async def _connect(url: str, deadline: float, alive: Callable[[], bool]) -> websockets.ClientConnection:
    while True:
        try:
            return await websockets.connect(url, subprotocols=[SUBPROTOCOL], max_size=None)
        except OSError:  # the server is not up yet
            if time.monotonic() > deadline or not alive():
                raise
            await asyncio.sleep(0.2)


async def _collect(url: str, topics: list[str], count: int, timeout_s: float,
                   alive: Callable[[], bool]) -> Received:
    deadline = time.monotonic() + timeout_s
    got = Received()
    topic_of: dict[int, str] = {}  # subscription id -> topic
    sub_of: dict[int, int] = {}  # channel id -> subscription id
    async with await _connect(url, deadline, alive) as ws:
        assert ws.subprotocol == SUBPROTOCOL

        async def subscribe(channel_ids: list[int]) -> None:
            subs = [{"id": sub_of[c], "channelId": c} for c in channel_ids]
            await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

        while time.monotonic() < deadline:
            try:
                frame = await asyncio.wait_for(ws.recv(), timeout=max(deadline - time.monotonic(), 0.01))
            except TimeoutError:
                break
            if isinstance(frame, str):
                message = json.loads(frame)
                if message.get("op") == "advertise":
                    new = [c for c in message["channels"] if c["topic"] not in got.channels]
                    got.channels.update({c["topic"]: c for c in new})
                    wanted = [c["id"] for c in new if c["topic"] in topics]
                    for c in wanted:
                        sub_of[c] = len(sub_of) + 1
                        topic_of[sub_of[c]] = next(t for t, ch in got.channels.items() if ch["id"] == c)
                    if wanted:
                        await subscribe(wanted)
                elif message.get("op") == "status" and UNKNOWN_CHANNEL in message.get("message", ""):
                    # a channel advertised while this client connected may not be subscribable at once
                    # (foxglove-sdk 0.30): ask again shortly, as the app's next subscribe would
                    channel = int(message["message"].rsplit(":", 1)[1])
                    await asyncio.sleep(0.5)
                    await subscribe([channel])
                continue
            subscription, timestamp, payload = parse_frame(frame)
            got.messages.setdefault(topic_of[subscription], []).append((timestamp, payload))
            if all(len(got.messages.get(t, [])) >= count for t in topics):
                break
    return got


def collect(url: str, topics: list[str], count: int, timeout_s: float,
            alive: Callable[[], bool] = lambda: True) -> Received:
    """Connect to ``url`` (retrying while ``alive()``), subscribe to ``topics`` as they are advertised, return
    once each has ``count`` messages or after ``timeout_s``; OSError if no connection was made."""
    return asyncio.run(_collect(url, topics, count, timeout_s, alive))
