"""The playback timeline: due times, rate, topic selection, pacing with a fake clock."""

from __future__ import annotations

import pytest

from qmacn_ros.bag.reader import RawMessage
from qmacn_ros.bag.timeline import Player, due_offsets, select, validate_rate


def _msgs(stamps_ms, topic="/a"):
    return [
        RawMessage(topic, "std_msgs/msg/String", int(t * 1e6), bytes([i])) for i, t in enumerate(stamps_ms)
    ]


class FakeTime:
    def __init__(self) -> None:
        self.now = 100.0
        self.sleeps: list[float] = []

    def clock(self) -> float:
        return self.now

    def sleep(self, s: float) -> None:
        self.sleeps.append(s)
        self.now += s


def test_due_offsets_follow_the_recording_scaled_by_rate():
    msgs = _msgs([1000, 1000, 1250, 2000])
    assert due_offsets(msgs) == [0.0, 0.0, 0.25, 1.0]
    assert due_offsets(msgs, rate=2.0) == [0.0, 0.0, 0.125, 0.5]
    assert due_offsets([], 1.0) == []


@pytest.mark.parametrize("rate", [0, -1, float("nan"), float("inf"), "2"])
def test_bad_rates_are_rejected(rate):
    with pytest.raises(ValueError, match="rate"):
        validate_rate(rate)


def test_select_filters_and_sorts_and_rejects_unknown_topics():
    msgs = _msgs([30, 10], "/a") + _msgs([20], "/b")
    assert [m.timestamp_ns for m in select(msgs, None)] == [10e6, 20e6, 30e6]
    assert [m.topic for m in select(msgs, ["/b"])] == ["/b"]
    with pytest.raises(ValueError, match="not in the bag: /c"):
        select(msgs, ["/a", "/c"])


def test_player_emits_each_message_when_due_and_in_order():
    fake = FakeTime()
    msgs = _msgs([0, 100, 100, 400])
    sent = []
    stats = Player(msgs, rate=2.0, clock=fake.clock, sleep=fake.sleep, max_sleep_s=0.03).run(
        lambda m: sent.append((m.data, round(fake.now - 100.0, 9)))
    )
    assert sent == [(b"\x00", 0.0), (b"\x01", 0.05), (b"\x02", 0.05), (b"\x03", 0.2)]
    assert stats.published == 4 and stats.max_lag_s == pytest.approx(0.0, abs=1e-9)
    assert max(fake.sleeps) <= 0.03 + 1e-12


def test_player_stops_when_asked_and_never_skips_late_messages():
    fake = FakeTime()
    msgs = _msgs([0, 1000, 2000])
    sent = []
    stats = Player(msgs, clock=fake.clock, sleep=fake.sleep).run(sent.append, lambda: fake.now > 101.5)
    assert len(sent) == 2 and stats.stopped_early
    fake2 = FakeTime()

    def slow_emit(m):  # each publication takes 1.5 s: later messages go out late, none is dropped
        sent2.append(m)
        fake2.now += 1.5

    sent2: list = []
    stats2 = Player(msgs, clock=fake2.clock, sleep=fake2.sleep).run(slow_emit)
    assert len(sent2) == 3 and stats2.max_lag_s == pytest.approx(1.0)
