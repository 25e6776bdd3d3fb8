"""Truncated, unclosed, corrupt and killed bags: read what is there, say what is not."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from bag_synthetic import synthetic_run, write_run

from qmacn_ros.bag.analyze import main as analyze_main
from qmacn_ros.bag.reader import BagReadError, read_bag
from qmacn_ros.bag.writer import BagWriterConfig

ROOT = Path(__file__).resolve().parents[1]


def _bag(tmp_path, **config):
    run = synthetic_run(n_episodes=2, steps=5)
    write_run(tmp_path / "bag", run, BagWriterConfig(**config) if config else None)
    return run, tmp_path / "bag", tmp_path / "bag" / "bag_0.mcap"


@pytest.mark.slow
def test_truncation_anywhere_yields_a_prefix_and_a_report(tmp_path):
    run, bag, mcap = _bag(tmp_path, flush_bytes=1500)
    full = mcap.read_bytes()
    (bag / "metadata.yaml").unlink()  # the recorder never closed it
    expected = [r.cdr() for r in run]
    lengths = set()
    for cut in range(0, len(full), 211):
        mcap.write_bytes(full[:cut])
        try:
            contents = read_bag(bag)
        except BagReadError as exc:  # only a file cut inside its magic is unreadable
            assert cut < 8, cut
            assert "not an MCAP file" in str(exc)
            continue
        got = [m.data for m in contents.messages]
        assert got == expected[: len(got)], cut
        lengths.add(len(got))
        assert not contents.complete and contents.method == "salvage"
        assert any("no metadata.yaml" in p for p in contents.problems)
    assert len(lengths) >= 4 and max(lengths) == len(expected)  # a cut in the summary loses nothing


def test_truncated_file_of_a_closed_bag_falls_back_to_salvage(tmp_path):
    run, bag, mcap = _bag(tmp_path, flush_bytes=1500)
    mcap.write_bytes(mcap.read_bytes()[:-300])
    contents = read_bag(bag)
    assert contents.method == "salvage" and not contents.complete
    assert any("standard reader failed" in p for p in contents.problems)
    assert [m.data for m in contents.messages] == [r.cdr() for r in run]  # only the summary was cut


@pytest.mark.parametrize("compression", ["none", "zstd"])
def test_corrupt_chunk_is_reported_and_skipped(tmp_path, compression):
    run, bag, mcap = _bag(tmp_path, flush_bytes=1500, compression=compression)
    data = bytearray(mcap.read_bytes())
    pos, chunks = 8, []
    while pos < len(data):
        op, length = data[pos], int.from_bytes(data[pos + 1 : pos + 9], "little")
        if op == 0x06:
            chunks.append((pos, length))
        if op == 0x0F:
            break
        pos += 9 + length
    assert len(chunks) >= 3
    start, length = chunks[1]
    data[start + 9 + length - 5] ^= 0xFF  # a byte of the chunk's messages
    mcap.write_bytes(bytes(data))
    (bag / "metadata.yaml").unlink()
    contents = read_bag(bag)
    # uncompressed: the CRC fails; zstd: the frame does not decompress (or then the CRC fails)
    assert any(("checksum" in p.lower() or compression == "zstd") and "lost" in p for p in contents.problems)
    got = [m.data for m in contents.messages]
    expected = [r.cdr() for r in run]
    assert 0 < len(got) < len(expected)
    assert all(g in expected for g in got)
    assert got[0] == expected[0] and got[-1] == expected[-1]


def test_unreadable_inputs_give_clear_errors(tmp_path):
    with pytest.raises(BagReadError, match="no such bag"):
        read_bag(tmp_path / "nothing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagReadError, match=r"no \.mcap files"):
        read_bag(tmp_path / "empty")
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "junk_0.mcap").write_bytes(b"this is not mcap at all")
    with pytest.raises(BagReadError, match="not an MCAP file"):
        read_bag(tmp_path / "junk")
    assert analyze_main([str(tmp_path / "junk"), "--out", str(tmp_path / "out")]) == 1


_CHILD = textwrap.dedent("""
    import sys, time
    sys.path.insert(0, {test_dir!r})
    from bag_synthetic import synthetic_run, TYPES
    from qmacn_ros.bag.writer import BagWriter, BagWriterConfig, qos_profile
    run = synthetic_run(n_episodes=40, steps=10)
    writer = BagWriter({bag!r}, BagWriterConfig(flush_interval_s=3600.0, flush_bytes=1 << 30,
                                                compression={compression!r}, max_file_bytes={max_file_bytes}))
    for topic, msgtype in TYPES.items():
        writer.add_topic(topic, msgtype, [qos_profile()])
    for i, r in enumerate(run):
        writer.write(r.topic, r.timestamp_ns, r.cdr())
        if i % 25 == 24:
            writer.flush()
            print(i + 1, flush=True)
        time.sleep(0.001)
    print("done", flush=True)
    time.sleep(60)
""")


@pytest.mark.parametrize(("compression", "max_file_bytes"), [("none", 0), ("zstd", 0), ("zstd", 30_000)])
def test_writer_killed_with_sigkill_keeps_everything_up_to_its_last_flush(
    tmp_path, compression, max_file_bytes
):
    bag = tmp_path / "bag"
    script = _CHILD.format(test_dir=str(ROOT / "test"), bag=str(bag), compression=compression,
                           max_file_bytes=max_file_bytes)
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    child = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True, env=env)
    try:
        flushed = 0
        for _ in range(4):  # wait for four flushes, then kill between flushes
            line = child.stdout.readline().strip()
            assert line and line != "done", line
            flushed = int(line)
        child.send_signal(signal.SIGKILL)
        child.wait(timeout=30)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
        child.stdout.close()
    assert child.returncode == -signal.SIGKILL
    contents = read_bag(bag)
    expected = [r.cdr() for r in synthetic_run(n_episodes=40, steps=10)]
    got = [m.data for m in contents.messages]
    assert len(got) >= flushed == 100
    assert got == expected[: len(got)]
    if max_file_bytes:  # closing a file at a split writes what is pending too: more than the flushes
        assert len(list(bag.glob("*.mcap"))) >= 2
    else:
        assert len(got) % 25 == 0  # whole flushes only: nothing half-written is returned
    assert not contents.complete
    assert any("no metadata.yaml" in p for p in contents.problems)


def test_repair_turns_a_killed_bag_into_a_closed_one(tmp_path):
    from rosbags.highlevel import AnyReader

    from qmacn_ros.bag.repair import main as repair_main

    run, bag, mcap = _bag(tmp_path, flush_bytes=1500, compression="none")  # half the file: half the data
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    (bag / "metadata.yaml").unlink()
    salvaged = [m.data for m in read_bag(bag).messages]
    assert repair_main([str(bag), str(tmp_path / "fixed")]) == 0
    assert repair_main([str(bag), str(tmp_path / "fixed")]) == 2  # never overwrites
    with AnyReader([tmp_path / "fixed"]) as reader:
        fixed = [(c.topic, t, bytes(raw)) for c, t, raw in reader.messages()]
    assert [d for _, _, d in fixed] == salvaged and 0 < len(salvaged) < len(run)
    assert [(t, s) for t, s, _ in fixed] == [(r.topic, r.timestamp_ns) for r in run[: len(fixed)]]
    contents = read_bag(tmp_path / "fixed")
    assert (
        contents.complete and contents.topics["/fleet/users"].offered_qos[0].depth == 100  # bag_synthetic.QOS
    )


def test_bags_written_by_rosbags_own_writer_are_read_and_salvaged(tmp_path):
    """A bag from another writer (rosbags: schemas inside 1 MiB chunks) reads, and salvages when cut."""
    from bag_synthetic import TYPES
    from rosbags.rosbag2 import StoragePlugin, Writer

    from qmacn_ros.bag.typestore import fleet_typestore

    run = synthetic_run(n_episodes=3, steps=5)
    store = fleet_typestore()
    with Writer(tmp_path / "other", version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {t: writer.add_connection(t, ty, typestore=store) for t, ty in TYPES.items()}
        for r in run:
            writer.write(conns[r.topic], r.timestamp_ns, r.cdr())
    assert analyze_main([str(tmp_path / "other"), "--out", str(tmp_path / "out")]) == 0
    mcap = tmp_path / "other" / "other.mcap"
    mcap.write_bytes(mcap.read_bytes()[:-100])  # summary cut: rosbags refuses, the data is all there
    contents = read_bag(tmp_path / "other")
    assert contents.method == "salvage"
    assert [m.data for m in contents.messages] == [r.cdr() for r in run]
