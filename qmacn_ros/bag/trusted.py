"""A bag without the ``EpisodeMetrics`` its key folder does not vouch for (``--keys`` of the bag tools).

The check itself is :class:`qmacn_ros.interface.metrics_auth.MetricsCheck` (given in as ``why_not``, a
message -> None or a reason): every recorded ``EpisodeMetrics`` that is unsigned (also every one of a bag
recorded before the sim signed them), altered, forged, of another run or undecodable is left out, and
each is described in one line.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

from qmacn_ros.bag.reader import BagContents
from qmacn_ros.interface import topics

WhyNot = Callable[[object], str | None]


def without_untrusted_metrics(contents: BagContents, why_not: WhyNot) -> tuple[BagContents, list[str]]:
    """``contents`` with the ``EpisodeMetrics`` that ``why_not`` rejects left out, and a line for each."""
    kept, lines = [], []
    for message in contents.messages:
        if message.msgtype != topics.EPISODE_METRICS.msgtype:
            kept.append(message)
            continue
        try:
            msg = contents.decode(message)
            reason, episode = why_not(msg), msg.episode
        except Exception as exc:  # corrupt CDR raises assorted errors inside rosbags
            reason, episode = f"undecodable ({exc})", "?"
        if reason is None:
            kept.append(message)
        else:
            lines.append(f"EpisodeMetrics of episode {episode} on {message.topic} at "
                         f"{message.timestamp_ns} ns ignored: {reason}")
    return dataclasses.replace(contents, messages=kept), lines
