"""A bag without the ``EpisodeMetrics`` its key folder does not vouch for (``--keys`` of the bag tools).

The check itself is :class:`qmacn_ros.interface.metrics_auth.MetricsCheck` (given in as ``why_not``, a
message -> None or a reason): every recorded ``EpisodeMetrics`` that is unsigned (also every one of a bag
recorded before the sim signed them), altered, forged, of another run or undecodable is left out, and
each is described in one line. So is a *replay*: a genuine message recorded again with the signature of
one already taken (a keyless participant re-publishing it, or a restarted recorder taking a latched one
again). The sim signs each episode's metrics once, with its boot in the stamp, so a second copy of the same
signature is never a new episode; a restarted sim's episodes carry a new boot and pass.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

from qmacn_ros.bag.reader import BagContents
from qmacn_ros.interface import topics

WhyNot = Callable[[object], str | None]


def without_untrusted_metrics(contents: BagContents, why_not: WhyNot) -> tuple[BagContents, list[str]]:
    """``contents`` with the ``EpisodeMetrics`` that ``why_not`` rejects left out, and a line for each."""
    kept, lines, taken = [], [], set()
    for message in contents.messages:
        if message.msgtype != topics.EPISODE_METRICS.msgtype:
            kept.append(message)
            continue
        try:
            msg = contents.decode(message)
            reason, episode = why_not(msg), msg.episode
            signature = bytes(getattr(msg, "signature", b""))  # bags from before the signature: none
        except Exception as exc:  # corrupt CDR raises assorted errors inside rosbags
            reason, episode, signature = f"undecodable ({exc})", "?", b""
        if reason is None and signature in taken:
            reason = "replayed (a copy of one already taken)"
        if reason is None:
            taken.add(signature)
            kept.append(message)
        else:
            lines.append(f"EpisodeMetrics of episode {episode} on {message.topic} at "
                         f"{message.timestamp_ns} ns ignored: {reason}")
    return dataclasses.replace(contents, messages=kept), lines
