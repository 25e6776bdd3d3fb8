"""The README's node-by-node commands run as printed (#25 item 8), so the README cannot drift from the code.

The lines are parsed out of README.md: the fenced block under "Nodes one by one" (pip-only: the executables
env.sh puts on PATH) and the ``ros2 run`` lines of the system-ROS install block (run through a ``ros2``
that resolves ``ros2 run qmacn_ros EXE`` to the installed EXE, as a system ROS does). Each runs in a folder
of its own that holds the repository's ``config/`` (the README says to run them in the repository's
folder; what they write, keys and bag, lands in that folder), on a ROS domain of its own. The one change:
the sim's line gets a short episode count appended.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import signal
import subprocess
import time
from pathlib import Path

import pytest
import yaml
from conftest import unique_domain_id

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
EXE_DIR = ROOT / "install" / "qmacn_ros" / "lib" / "qmacn_ros"
NODES = {"sim", "agent", "learner", "recorder", "foxglove_bridge"}  # long-running; the rest run to their end
SHORT = ["-p", "training_episodes:=1", "-p", "inference_episodes:=1", "-p", "max_steps_per_episode:=4",
         "-p", "summary_path:=summary.json"]

pytestmark = pytest.mark.skipif(not (EXE_DIR / "sim").exists(), reason="not set up: run scripts/setup.sh")


def fenced_block(heading: str, text: str | None = None) -> list[str]:
    """The command lines of the first fenced block after the Markdown heading ``heading``."""
    text = README.read_text() if text is None else text
    match = re.search(rf"^#+ {re.escape(heading)}\n(.*?)^```\n(.*?)^```", text, re.MULTILINE | re.DOTALL)
    assert match, f"README.md has no fenced block under '{heading}'"
    return [line.split("  #")[0].strip() for line in match.group(2).splitlines() if line.strip()]


def test_the_parser_reads_a_block_under_its_heading():
    text = "## A\n```\nx\n```\n### Nodes\nsome text\n\n```\nqmacn-keys k   # keys\n\nsim -p a:=1\n```\n"
    assert fenced_block("Nodes", text) == ["qmacn-keys k", "sim -p a:=1"]
    with pytest.raises(AssertionError):
        fenced_block("Missing", text)


def test_the_node_lines_make_keys_and_give_every_node_their_folder():
    lines = fenced_block("Nodes one by one")
    words = [shlex.split(line) for line in lines]
    assert words[0][0] == "qmacn-keys"
    keys = words[0][1]
    nodes = [w for w in words if w[0] in NODES]
    assert {w[0] for w in nodes} >= {"sim", "agent", "learner", "recorder"}
    assert all(f"key_dir:={keys}" in w for w in nodes), lines
    uavs = sorted(int(word.split(":=")[1]) for w in nodes if w[0] == "agent" for word in w
                  if word.startswith("uav_id:="))
    assert uavs == [0, 1, 2, 3]  # the default profile's 4 UAVs: one agent each, each in its namespace
    assert sorted(w[w.index("-r") + 1] for w in nodes if w[0] == "agent") == [f"__ns:=/fleet/uav_{m}"
                                                                              for m in range(4)]


def _env(domain_id: int, path_prefix: Path | None = None) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("ROS_")}
    env.update(ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1")
    if path_prefix is not None:
        env["PATH"] = f"{path_prefix}:{env['PATH']}"
    return env


def _start(line: str, cwd: Path, env: dict, log: Path) -> subprocess.Popen:
    with log.open("w") as out:
        return subprocess.Popen(["bash", "-c", line], cwd=cwd, env=env, stdout=out, stderr=subprocess.STDOUT,
                                start_new_session=True)


def _stop(procs: list[subprocess.Popen]) -> None:
    """Ctrl-C every process still running (the recorder closes its bag), then wait for it."""
    for proc in procs:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGINT)
    for proc in procs:
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


@pytest.mark.processes
def test_the_node_by_node_commands_run_as_printed(tmp_path, reaper):
    (tmp_path / "config").symlink_to(ROOT / "config")
    env = _env(unique_domain_id())
    procs, logs = [], {}
    for i, line in enumerate(fenced_block("Nodes one by one")):
        exe = shlex.split(line)[0]
        if exe not in NODES:  # a tool: it must finish first (the keys)
            done = subprocess.run(["bash", "-c", line], cwd=tmp_path, env=env, capture_output=True, text=True,
                                  timeout=120)
            assert done.returncode == 0, f"{line}\n{done.stdout}{done.stderr}"
            continue
        if exe == "sim":
            line = f"{line} {shlex.join(SHORT)}"
        logs[f"{i}-{exe}"] = tmp_path / f"{i}-{exe}.log"
        procs.append(_start(line, tmp_path, env, logs[f"{i}-{exe}"]))
        reaper.append(procs[-1])
    sim = procs[-1]
    try:
        sim.wait(timeout=300)
    finally:
        others_alive = {p.args[2].split()[0]: p.poll() is None for p in procs[:-1]}
        _stop(procs)
    text = {name: path.read_text() for name, path in logs.items()}
    sim_log = next(t for n, t in text.items() if n.endswith("-sim"))
    assert sim.returncode == 0, "\n".join(f"--- {n}\n{t[-3000:]}" for n, t in text.items())
    assert all(others_alive.values()), others_alive  # the learner, recorder and agents ran the whole time
    for name, log in text.items():
        assert "configuration error" not in log and "authentication is on" not in log, f"{name}:\n{log}"
        assert "rejected" not in log, f"{name}:\n{log}"  # every node signs what the others check
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["episodes"] == 2 and summary["steps"] == 8, summary  # 1 training + 1 inference, 4 steps
    assert summary["move_timeouts"] == 0, summary  # every agent answered every step: they exchanged moves
    assert "done:" in sim_log
    bag = tmp_path / "runs" / "nodes-bag"
    assert (bag / "metadata.yaml").is_file(), sorted(p.name for p in tmp_path.rglob("*"))
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]}
    assert counts.get("/fleet/uav_states", 0) >= 8 * 4, counts  # 4 UAVs per step, every step recorded
    assert all(counts.get(f"/fleet/uav_{m}/move", 0) >= 8 for m in range(4)), counts


@pytest.mark.processes
def test_the_system_ros_lines_start_the_sim(tmp_path, reaper):
    """``ros2 run qmacn_ros qmacn-keys ...`` and ``ros2 run qmacn_ros sim ...`` of the install section, in a
    workspace folder whose ``install/`` is this build: the keys are made and the sim starts (it then waits
    for its peers) instead of stopping at the key check."""
    lines = [line for line in fenced_block("System ROS 2 Jazzy (Ubuntu 24.04, `/opt/ros/jazzy`)")
             if line.startswith("ros2 run qmacn_ros ")]
    assert [shlex.split(line)[3] for line in lines] == ["qmacn-keys", "sim"], lines
    (tmp_path / "install").symlink_to(ROOT / "install")
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    (bin_dir / "ros2").write_text(f'#!/usr/bin/env bash\n[[ "$1" == run && "$2" == qmacn_ros ]] || exit 64\n'
                                  f'exe="$3"; shift 3\nexec {EXE_DIR}/"$exe" "$@"\n')
    (bin_dir / "ros2").chmod(0o755)
    env = _env(unique_domain_id(), bin_dir)
    done = subprocess.run(["bash", "-c", lines[0]], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    log = tmp_path / "sim.log"
    sim = _start(lines[1], tmp_path, env, log)
    reaper.append(sim)
    deadline = time.monotonic() + 120
    while "spinning on the" not in log.read_text() and sim.poll() is None and time.monotonic() < deadline:
        time.sleep(0.5)
    running = sim.poll() is None
    _stop([sim])
    assert running and "spinning on the" in log.read_text(), log.read_text()
