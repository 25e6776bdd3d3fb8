"""``qmacn-analyze BAG --out DIR``: per-episode metrics, CSV and plots from a recorded fleet bag.

Writes to DIR: ``episodes.csv`` (rebuilt metrics, the live ``EpisodeMetrics`` next to them and
whether they agree), ``metrics.png`` (curves over episodes), ``map_episode_<n>.png`` (trajectories
over the users with coverage; the last episode of each mode, or ``--episode``) and ``report.txt``
(how the bag was read, what was missing or unreadable). ``--keys DIR`` (the run's key folder): only
the ``EpisodeMetrics`` the run's sim signed are trusted; the others are left out and listed in the report.

Exit status: 0 the bag is complete, nothing is missing and every rebuilt metric equals the live one;
3 the bag was incomplete (truncated, corrupt, not closed), an episode lacks messages or its metrics
disagree (the outputs hold what could be read); 1 nothing could be read; 2 bad arguments.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import math
import sys
from pathlib import Path

from qmacn_ros.bag.gaps import episode_gaps, gap_lines, index_steps
from qmacn_ros.bag.metrics import (
    EPISODE_METRICS,
    EXPERIENCE,
    UAV_STATE,
    USER_STATES,
    EpisodeRow,
    collect,
    compare,
    rebuild,
)
from qmacn_ros.bag.reader import BagContents, BagReadError, read_bag
from qmacn_ros.bag.trusted import WhyNot, without_untrusted_metrics
from qmacn_ros.env.episode_metrics import EPISODE_COLUMNS
from qmacn_ros.interface import topics
from qmacn_ros.interface.metrics_auth import MetricsCheck
from qmacn_ros.schema import ConfigError

_TYPES = {UAV_STATE, USER_STATES, EXPERIENCE, EPISODE_METRICS}
MARKER_ARRAY = topics.MARKERS.msgtype


def coverage_radius_from_markers(contents: BagContents) -> float | None:
    """The sim's coverage disc radius (``coverage`` cylinder markers, scale.x = diameter), if recorded."""
    for message in contents.messages:
        if message.msgtype != MARKER_ARRAY:
            continue
        try:
            markers = contents.decode(message).markers
        except Exception:  # a corrupt marker message: try the next one
            continue
        discs = [m.scale.x / 2.0 for m in markers if m.ns == "coverage" and m.scale.x > 0]
        if discs:
            return float(max(discs))
    return None


def decode_fleet_messages(contents: BagContents) -> tuple[list[tuple[str, int, object]], list[str]]:
    """Decode the messages metrics need; undecodable ones are counted per topic, not fatal."""
    decoded, failures = [], {}
    for message in contents.messages:
        if message.msgtype not in _TYPES:
            continue
        try:
            decoded.append((message.msgtype, message.timestamp_ns, contents.decode(message)))
        except Exception as exc:  # corrupt CDR raises assorted errors inside rosbags
            failures.setdefault(message.topic, [0, str(exc)])[0] += 1
    problems = [
        f"{topic}: {n} messages could not be decoded (first error: {err})"
        for topic, (n, err) in sorted(failures.items())
    ]
    return decoded, problems


def _fmt(value: float) -> str:
    return "" if isinstance(value, float) and math.isnan(value) else repr(value)


def write_csv(rows: list[EpisodeRow], path: Path) -> None:
    """One line per episode; per-UAV energies as ``..._uav<m>`` columns."""
    n_uavs = max((len(r.energy_consumed_j_per_uav) for r in rows), default=0)
    uav_cols = [f"{name}_uav{m}" for name in ("energy_consumed_j", "final_residual_j") for m in range(n_uavs)]
    live_cols = [
        "live_total_reward",
        "live_mean_support_rate",
        "live_mean_total_qos",
        "live_mean_overlap",
        "live_mean_residual_j",
        "live_move_timeouts",
        "live_epsilon",
        "live_policy_version",
    ]
    header = [
        "episode",
        "mode",
        "steps",
        *EPISODE_COLUMNS,
        *uav_cols,
        "reward_source",
        *live_cols,
        "matches_live",
        "problems",
        "notes",
    ]
    with path.open("w", newline="") as fh:
        out = csv.writer(fh)
        out.writerow(header)
        for r in rows:
            per_uav = []
            for values in (r.energy_consumed_j_per_uav, r.final_residual_j_per_uav):
                per_uav += [_fmt(values[m]) if m < len(values) else "" for m in range(n_uavs)]
            columns = r.columns
            diffs = compare(r)
            out.writerow(
                [
                    r.episode,
                    r.mode,
                    r.steps,
                    *(_fmt(columns[k]) for k in EPISODE_COLUMNS),
                    *per_uav,
                    r.reward_source,
                    *["" if r.live is None else getattr(r.live, c[5:]) for c in live_cols],
                    "" if r.live is None else ("yes" if not diffs else "no"),
                    "; ".join([*r.problems, *diffs]),
                    "; ".join(r.notes),
                ]
            )


def analyze(bag: Path, out: Path, map_episodes: list[int] | None = None,
            why_not: WhyNot | None = None) -> tuple[int, str]:
    """Run the whole analysis; returns (exit status, report text). ``why_not`` (``--keys``): the check of
    each ``EpisodeMetrics``; those it rejects are left out and listed, without changing the status."""
    from qmacn_ros.bag.plots import plot_map, plot_metric_curves  # matplotlib only when plotting

    contents, rejected = read_bag(bag), None
    if why_not is not None:
        contents, rejected = without_untrusted_metrics(contents, why_not)
    decoded, problems = decode_fleet_messages(contents)
    traces = collect(decoded, problems)
    rows = [rebuild(t) for t in traces]
    steps_index = index_steps(contents.messages)
    n_uavs = max((t.n_uavs() for t in traces), default=0)
    for i, t in enumerate(traces):  # messages per topic against the steps played
        gap_problems, gap_notes = episode_gaps(t, steps_index, n_uavs)
        if gap_problems or gap_notes:
            rows[i] = dataclasses.replace(rows[i], problems=rows[i].problems + tuple(gap_problems),
                                          notes=rows[i].notes + tuple(gap_notes))
    if steps_index.unreadable:
        problems.append(f"{steps_index.unreadable} per-step messages without a readable (episode, step)")
    latest = {t.episode: t for t in traces}  # a map shows the latest trace of an episode number
    out.mkdir(parents=True, exist_ok=True)
    write_csv(rows, out / "episodes.csv")
    written = ["episodes.csv"]
    if rows:
        plot_metric_curves(rows, out / "metrics.png")
        written.append("metrics.png")
    if map_episodes is None:
        map_episodes = sorted(
            {max(r.episode for r in rows if r.mode == mode) for mode in {r.mode for r in rows}}
        )
    radius = coverage_radius_from_markers(contents)
    for episode in map_episodes:
        if episode not in latest:
            problems.append(f"--episode {episode}: no such episode in the bag")
            continue
        plot_map(latest[episode], out / f"map_episode_{episode}.png", radius)
        written.append(f"map_episode_{episode}.png")

    mismatched = [r for r in rows if compare(r)]
    lines = [contents.report(), *[f"problem: {p}" for p in problems],
             *([] if rejected is None else [f"untrusted EpisodeMetrics ignored: {len(rejected)}",
                                             *[f"  {r}" for r in rejected]]),
             "messages against the steps played (finished episodes):",
             *gap_lines(traces, steps_index, n_uavs),
             f"episodes: {len(rows)}"]
    for r in rows:
        state = "no live metrics" if r.live is None else ("matches live" if not compare(r) else "DIFFERS")
        lines.append(
            f"  episode {r.episode} [{r.mode}] steps={r.steps} reward={r.total_reward:.6g} "
            f"support={r.mean_support_rate:.4f} qos={r.mean_total_qos:.4f} "
            f"overlap={r.mean_overlap:.4f}: {state}"
        )
        lines += [f"    {p}" for p in (*r.problems, *compare(r))]
        lines += [f"    note: {n}" for n in r.notes]
    lines.append(f"wrote: {', '.join(str(out / w) for w in written)}")
    report = "\n".join(lines)
    (out / "report.txt").write_text(report + "\n")
    ok = contents.complete and not problems and not mismatched and not any(r.problems for r in rows)
    return (0 if ok else 3), report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="qmacn-analyze", description=__doc__.split("\n\n")[0])
    parser.add_argument("bag", type=Path, help="rosbag2 directory (or one .mcap file)")
    parser.add_argument("--out", type=Path, required=True, help="output directory")
    parser.add_argument(
        "--episode",
        type=int,
        action="append",
        default=None,
        help="episode to draw a map of (repeatable; default: the last of each mode)",
    )
    parser.add_argument("--keys", type=Path, metavar="DIR",
                        help="the run's key folder: trust only the EpisodeMetrics its sim signed "
                             "(the others are ignored and listed in the report)")
    args = parser.parse_args(argv)
    try:
        check = MetricsCheck.from_folder(args.keys) if args.keys is not None else None
    except ConfigError as exc:
        print(f"qmacn-analyze: {exc}", file=sys.stderr)
        return 2
    try:
        status, report = analyze(args.bag, args.out, args.episode, check and check.why_not)
    except BagReadError as exc:
        print(f"qmacn-analyze: {exc}", file=sys.stderr)
        return 1
    print(report)
    return status


if __name__ == "__main__":
    sys.exit(main())
