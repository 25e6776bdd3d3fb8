"""The keyless attacker's pure parts and its command line (qmacn_ros/nodes/attacker.py; #26 item 4).

Its attacks on a running fleet are test_fleet_attack_script.py's.
"""

from __future__ import annotations

import argparse
import subprocess
import sys

import pytest

pytest.importorskip("rclpy", reason="rclpy missing: source scripts/env.sh (scripts/test.sh does)")
pytest.importorskip("qmacn_msgs.msg", reason="qmacn_msgs not built: run scripts/setup.sh")

from qmacn_ros.nodes.attacker import BURST_S, UNLIMITED_BATCH, Pacer, parse_rate


def test_pacer_keeps_the_rate_and_drops_a_backlog_beyond_one_burst():
    pacer = Pacer(1000.0)
    assert pacer.due(0.0) == 0
    assert pacer.due(0.0105) == 10  # 10.5 ms at 1000/s: 10 whole messages due
    pacer.sent += 10
    assert pacer.due(0.0105) == 0
    assert pacer.due(0.0125) == 2
    pacer.sent += 2
    # descheduled for 1 s: at most one burst (50 ms = 50 messages) is caught up, then the rate goes on
    assert pacer.due(1.0125) == 1000 * BURST_S
    pacer.sent += 50
    assert pacer.due(1.0125) == 0
    assert pacer.due(1.0225) == 10


def test_an_unlimited_pacer_sends_a_batch_every_time():
    pacer = Pacer(None)
    assert pacer.due(0.0) == pacer.due(100.0) == UNLIMITED_BATCH


def test_rates_parse_and_bad_ones_are_refused():
    assert parse_rate("unlimited") is None
    assert parse_rate("5000") == 5000.0 and parse_rate("20000") == 20000.0
    for bad in ("0", "-5", "nan", "inf", "fast", "1e8"):
        with pytest.raises(argparse.ArgumentTypeError):
            parse_rate(bad)


@pytest.mark.parametrize(("args", "says"), [
    (["flood"], "the following arguments are required: --rate"),
    (["flood", "--rate", "lots"], "--rate: must be messages/s or 'unlimited'"),
    (["flood", "--rate", "100", "--uav", "256"], "--uav must be a UAV id in 0..255"),
    (["forge-metrics", "--count", "0"], "--count: must be a whole number >= 1"),
    (["--duration", "-1", "forge-metrics"], "--duration: must be >= 0 seconds"),
    (["--out", "/no/such/folder/x.json", "forge-metrics"], "--out: no such folder"),
    (["replay", "--uavs", "0"], "--uavs: must be a whole number >= 1"),
    (["replay", "--uavs", "257"], "--uavs must be in 1..256"),
    (["replay", "--delay", "soon"], "--delay: must be a number of seconds"),
    (["replay", "--from-bag", "/no/such/bag"], "--from-bag: no such bag /no/such/bag"),
    ([], "the following arguments are required: mode"),
])
def test_usage_errors_exit_2_and_name_the_argument(args, says):
    proc = subprocess.run([sys.executable, "-m", "qmacn_ros.nodes.attacker", *args], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 2
    assert says in proc.stderr
