"""Signed EpisodeMetrics (#26 item 2): the sim's HMAC over every field, checked by qmacn-analyze --keys."""

from __future__ import annotations

import csv
import dataclasses
import hmac
import shutil
import struct
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from bag_synthetic import TOPIC_METRICS, Recorded, synthetic_run, write_run

from qmacn_ros.bag.analyze import main as analyze_main
from qmacn_ros.bag.older import deserialize
from qmacn_ros.bag.reader import read_bag
from qmacn_ros.bag.typestore import fleet_typestore
from qmacn_ros.fleet.auth import sim_auth
from qmacn_ros.fleet.key_files import load_hmac_key, load_run_id, make_keys, new_run
from qmacn_ros.interface.metrics_auth import TAG_METRICS, MetricsCheck, metrics_bytes, sign_metrics

OLD_BAG = Path(__file__).resolve().parent / "data" / "bag_before_25"


def _metrics(**changes) -> SimpleNamespace:
    values = dict(episode=3, mode="training", steps=5, total_reward=-1.25, mean_support_rate=0.5,
                  mean_total_qos=2.0, mean_overlap=0.25, energy_consumed_j=[10.0, 20.0],
                  final_residual_j=[990.0, 980.0], mean_residual_j=985.0, move_timeouts=1, epsilon=0.5,
                  policy_version=7, signature=b"")
    return SimpleNamespace(**{**values, **changes})


@pytest.fixture
def keys(tmp_path) -> Path:
    make_keys(tmp_path / "keys", 2)
    new_run(tmp_path / "keys")
    return tmp_path / "keys"


def test_metrics_bytes_by_hand():
    """Tag, stamp, then every field little-endian (packed here independently of the module)."""
    fresh = bytes(range(16))
    want = (TAG_METRICS + fresh + struct.pack("<I", 3) + struct.pack("<I", 8) + b"training"
            + struct.pack("<I", 5) + struct.pack("<d", -1.25) + struct.pack("<d", 0.5)
            + struct.pack("<d", 2.0) + struct.pack("<d", 0.25)
            + struct.pack("<I", 2) + struct.pack("<2d", 10.0, 20.0)
            + struct.pack("<I", 2) + struct.pack("<2d", 990.0, 980.0) + struct.pack("<d", 985.0)
            + struct.pack("<I", 1) + struct.pack("<f", 0.5) + struct.pack("<Q", 7))
    assert metrics_bytes(_metrics(), fresh) == want


def test_the_sims_signature_verifies_and_nothing_else_does(keys):
    sim = sim_auth(True, str(keys), 2)
    check = MetricsCheck.from_folder(keys)
    genuine = sim.sign_metrics(_metrics())
    assert len(genuine.signature) == 16 + 32
    run_id, boot_id = struct.unpack_from("<QQ", genuine.signature)
    assert (run_id, boot_id) == (load_run_id(keys), sim.boot_id)
    want = hmac.digest(load_hmac_key(keys / "experience.key"), metrics_bytes(genuine, genuine.signature[:16]),
                       "sha256")
    assert genuine.signature[16:] == want
    assert check.why_not(genuine) is None
    assert check.why_not(_metrics()) == "unsigned"  # a forger without the key, or an old bag
    assert check.why_not(SimpleNamespace(**{k: v for k, v in vars(_metrics()).items() if k != "signature"})) \
        == "unsigned"  # a definition without the field
    for name, value in (("total_reward", float("nan")), ("episode", 0), ("mode", "inference"),
                        ("final_residual_j", [990.0, 981.0]), ("policy_version", 8)):
        altered = _metrics(**{name: value}, signature=genuine.signature)
        assert check.why_not(altered) == "bad signature", name
    forged = sign_metrics(_metrics(), bytes(32), genuine.signature[:16])  # a key of its own
    assert check.why_not(forged) == "bad signature"
    assert sim_auth(False, "", 2).sign_metrics(_metrics()).signature[:8] == bytes(8)  # off: stamp only
    new_run(keys)  # a later run on the same keys: the earlier run's genuine metrics are a replay
    assert MetricsCheck.from_folder(keys).why_not(genuine) == f"of another run ({run_id:016x})"


def _fields(msg: object) -> dict:
    return {f.name: getattr(msg, f.name) for f in dataclasses.fields(msg)}


def _signed_run(keys: Path) -> list[Recorded]:
    """A synthetic run whose EpisodeMetrics the sim of ``keys`` signed, and one forged EpisodeMetrics (the
    issue's: a second episode 0 with NaN rewards) after episode 0's."""
    run = synthetic_run(n_episodes=3, steps=4, seed=5)
    sim = sim_auth(True, str(keys), 2)
    out = []
    for r in run:
        if r.topic == TOPIC_METRICS:
            r.msg.signature = np.frombuffer(sim.sign_metrics(SimpleNamespace(**_fields(r.msg))).signature,
                                            dtype=np.uint8)
        out.append(r)
        if r.topic == TOPIC_METRICS and r.msg.episode == 0:
            metrics_type = fleet_typestore().types["qmacn_msgs/msg/EpisodeMetrics"]
            nan = float("nan")
            forged = metrics_type(**{**_fields(r.msg), "total_reward": nan, "mean_overlap": nan,
                                     "signature": np.frombuffer(bytes(48), dtype=np.uint8)})
            out.append(Recorded(TOPIC_METRICS, r.timestamp_ns + 1, forged))
    return out


def test_a_forged_episode_metrics_is_ignored_and_reported_with_keys(tmp_path, keys):
    write_run(tmp_path / "bag", _signed_run(keys))
    assert analyze_main([str(tmp_path / "bag"), "--out", str(tmp_path / "out"), "--keys", str(keys)]) == 0
    rows = list(csv.DictReader((tmp_path / "out" / "episodes.csv").open()))
    assert [int(r["episode"]) for r in rows] == [0, 1, 2]
    assert all(r["matches_live"] == "yes" and r["problems"] == "" for r in rows)
    report = (tmp_path / "out" / "report.txt").read_text()
    assert "untrusted EpisodeMetrics ignored: 1" in report
    assert "EpisodeMetrics of episode 0 on /fleet/episode_metrics" in report and "bad signature" in report
    # without the keys the forged one is trusted: the second episode 0 (exit 3)
    assert analyze_main([str(tmp_path / "bag"), "--out", str(tmp_path / "trusting")]) == 3
    rows = list(csv.DictReader((tmp_path / "trusting" / "episodes.csv").open()))
    assert [int(r["episode"]) for r in rows] == [0, 0, 1, 2]


def test_a_replayed_genuine_episode_metrics_is_left_out_with_keys(tmp_path, keys):
    run = [r for r in _signed_run(keys) if not (r.topic == TOPIC_METRICS and np.isnan(r.msg.total_reward))]
    metrics = [r for r in run if r.topic == TOPIC_METRICS]
    first, last = metrics[0], metrics[-1]
    replayed = [*run, Recorded(TOPIC_METRICS, last.timestamp_ns + 1, first.msg)]  # episode 0's, unchanged
    write_run(tmp_path / "bag", replayed)
    assert analyze_main([str(tmp_path / "bag"), "--out", str(tmp_path / "out"), "--keys", str(keys)]) == 0
    rows = list(csv.DictReader((tmp_path / "out" / "episodes.csv").open()))
    assert [int(r["episode"]) for r in rows] == [0, 1, 2]
    assert all(r["matches_live"] == "yes" for r in rows)
    report = (tmp_path / "out" / "report.txt").read_text()
    assert "untrusted EpisodeMetrics ignored: 1" in report
    assert "EpisodeMetrics of episode 0" in report and "replayed (a copy of one already taken)" in report


def test_keys_of_another_run_trust_no_metrics(tmp_path, keys):
    write_run(tmp_path / "bag", _signed_run(keys))
    new_run(keys)
    assert analyze_main([str(tmp_path / "bag"), "--out", str(tmp_path / "out"), "--keys", str(keys)]) == 3
    report = (tmp_path / "out" / "report.txt").read_text()
    assert "untrusted EpisodeMetrics ignored: 4" in report and report.count("of another run") == 3


def test_bags_from_before_are_analysed_without_keys_as_before(tmp_path, keys):
    """Unsigned bags (the synthetic runs, bag_before_25) analyse as before without --keys; with --keys
    none of their EpisodeMetrics is trusted."""
    write_run(tmp_path / "bag", synthetic_run(n_episodes=2, steps=3))
    assert analyze_main([str(tmp_path / "bag"), "--out", str(tmp_path / "out")]) == 0
    assert "untrusted" not in (tmp_path / "out" / "report.txt").read_text()
    old = tmp_path / "old"
    shutil.copytree(OLD_BAG, old)
    assert analyze_main([str(old), "--out", str(tmp_path / "old_out")]) == 0
    rows = list(csv.DictReader((tmp_path / "old_out" / "episodes.csv").open()))
    assert len(rows) == 3 and all(r["matches_live"] == "yes" for r in rows)
    assert "untrusted" not in (tmp_path / "old_out" / "report.txt").read_text()
    assert analyze_main([str(old), "--out", str(tmp_path / "old_keys"), "--keys", str(keys)]) == 3
    report = (tmp_path / "old_keys" / "report.txt").read_text()
    assert "untrusted EpisodeMetrics ignored: 3" in report and report.count(": unsigned") == 3


def test_a_missing_key_folder_is_a_usage_error(tmp_path, capsys):
    write_run(tmp_path / "bag", synthetic_run(n_episodes=1, steps=2))
    assert analyze_main([str(tmp_path / "bag"), "--out", str(tmp_path / "out"), "--keys",
                         str(tmp_path / "none")]) == 2
    assert "--keys" in capsys.readouterr().err


def test_old_metrics_bytes_read_as_todays_type_with_an_empty_signature():
    """qmacn-play republishes an old bag's EpisodeMetrics bytes as today's type: a bag recorded from that
    reads them with today's definition, the same fields and no signature (not trusted with --keys)."""
    old = read_bag(OLD_BAG)
    recorded = [m for m in old.messages if m.topic == TOPIC_METRICS]
    assert len(recorded) == 3
    store = fleet_typestore()
    with pytest.raises(Exception):  # noqa: B017 (rosbags raises assorted errors on short CDR)
        store.deserialize_cdr(recorded[0].data, recorded[0].msgtype)
    for message in recorded:
        was, now = old.decode(message), deserialize(store, message.data, message.msgtype)
        assert not hasattr(was, "signature") and len(now.signature) == 0
        for name in _fields(was):
            if name != "header":
                assert np.array_equal(getattr(was, name), getattr(now, name)), name
        assert now.episode == was.episode and now.total_reward == was.total_reward
    with pytest.raises(Exception):  # noqa: B017 (bytes cut anywhere else still do not decode)
        deserialize(store, recorded[0].data[:-8], recorded[0].msgtype)


def test_qmacn_play_leaves_out_what_its_keys_do_not_vouch_for(tmp_path, keys):
    """The filter qmacn-play --keys applies before publishing (bag/trusted.py), and its usage error."""
    from qmacn_ros.bag.trusted import without_untrusted_metrics
    from qmacn_ros.nodes.play import main as play_main

    write_run(tmp_path / "bag", _signed_run(keys))
    contents = read_bag(tmp_path / "bag")
    kept, lines = without_untrusted_metrics(contents, MetricsCheck.from_folder(keys).why_not)
    assert len(kept.messages) == len(contents.messages) - 1
    assert len(lines) == 1 and "bad signature" in lines[0]
    metrics = [kept.decode(m) for m in kept.messages if m.topic == TOPIC_METRICS]
    assert [m.episode for m in metrics] == [0, 1, 2] and all(np.isfinite(m.total_reward) for m in metrics)
    assert play_main([str(tmp_path / "bag"), "--keys", str(tmp_path / "none")]) == 2
