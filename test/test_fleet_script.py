"""scripts/fleet.sh as a user runs it: separate processes, a short run, no orphans on failure or Ctrl-C."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "fleet.sh"
EXE = ROOT / "install" / "qmacn_ros" / "lib" / "qmacn_ros" / "sim"

pytestmark = pytest.mark.skipif(not EXE.exists(), reason="not set up: run scripts/setup.sh")


def children(out: Path) -> dict[str, int]:
    """name -> pid of every process the script started (its pids file)."""
    path = out / "pids"
    if not path.exists():
        return {}
    return {name: int(pid) for name, pid in (line.split() for line in path.read_text().splitlines())}


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie is dead for our purposes
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def launch(out: Path, *args: str, path_prefix: Path | None = None) -> subprocess.Popen:
    env = {k: v for k, v in os.environ.items() if not k.startswith("ROS_")}
    if path_prefix is not None:
        env["PATH"] = f"{path_prefix}:{env['PATH']}"
    return subprocess.Popen(["bash", str(SCRIPT), "--out", str(out), "--timeout", "150", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env,
                            start_new_session=True)


def wait_for_children(proc: subprocess.Popen, out: Path, n: int, timeout_s: float = 60.0) -> dict[str, int]:
    deadline = time.monotonic() + timeout_s
    while len(children(out)) < n:
        assert proc.poll() is None, proc.communicate()[0]
        assert time.monotonic() < deadline, "the script did not start its processes"
        time.sleep(0.1)
    return children(out)


@pytest.fixture
def reaper():
    """Kill whatever a failed test left behind (the assertions check that nothing was)."""
    procs: list[subprocess.Popen] = []
    yield procs
    for proc in procs:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def fake_ros2(bin_dir: Path, calls: Path) -> Path:
    """A ``ros2`` command whose ``ros2 run qmacn_ros EXE`` runs the installed EXE (as a system ROS would)."""
    bin_dir.mkdir()
    script = bin_dir / "ros2"
    script.write_text(f"""#!/usr/bin/env bash
[[ "$1" == run && "$2" == qmacn_ros ]] || exit 64
echo "$3" >> {calls}
exe="$3"; shift 3
exec {EXE.parent}/"$exe" "$@"
""")
    script.chmod(0o755)
    return bin_dir


def test_short_fleet_run(tmp_path, reaper):
    """Also the `ros2 run` path: a ros2 command on PATH is used for every process."""
    out, calls = tmp_path / "run", tmp_path / "ros2_calls.txt"
    proc = launch(out, "--training", "1", "--inference", "1", "--max-steps", "6", "--move-timeout", "5",
                  path_prefix=fake_ros2(tmp_path / "bin", calls))
    reaper.append(proc)
    log, _ = proc.communicate(timeout=170)
    assert proc.returncode == 0, log
    assert "executables: ros2 run qmacn_ros" in log
    assert sorted(calls.read_text().split()) == ["agent"] * 4 + ["learner", "recorder", "sim"]
    pids = children(out)
    assert sorted(pids) == ["agent_0", "agent_1", "agent_2", "agent_3", "learner", "recorder", "sim"]
    assert not [name for name, pid in pids.items() if alive(pid)]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["episodes"] == 2 and summary["steps"] == 12
    assert [e["mode"] for e in summary["per_episode"]] == ["training", "inference"]
    assert summary["newest_policy_version"] >= 1  # the agents used the learner's parameters
    assert "[fleet]   episode 0 [training] steps=6" in log
    assert "[fleet] summary: 2 episodes, 12 steps" in log
    assert (out / "learner.pt").is_file()  # checkpoint written on the way out
    assert list((out / "bag").glob("*.mcap")) and (out / "bag" / "metadata.yaml").is_file()
    assert (out / "analysis" / "episodes.csv").is_file()


def test_a_dying_agent_stops_the_fleet(tmp_path, reaper):
    """Without a ros2 command: the installed executables."""
    out = tmp_path / "run"
    proc = launch(out, "--no-record", "--training", "1", "--inference", "0")
    reaper.append(proc)
    pids = wait_for_children(proc, out, 6)
    os.kill(pids["agent_2"], signal.SIGKILL)
    log, _ = proc.communicate(timeout=60)
    assert proc.returncode == 1, log
    assert "executables: /" in log and "FAILED: agent_2 exited" in log
    assert not [name for name, pid in pids.items() if alive(pid)]


def test_ctrl_c_stops_every_process(tmp_path, reaper):
    out = tmp_path / "run"
    proc = launch(out, "--training", "1", "--inference", "0")
    reaper.append(proc)
    pids = wait_for_children(proc, out, 7)
    os.kill(proc.pid, signal.SIGINT)  # what Ctrl-C sends to the script (its children have their own groups)
    log, _ = proc.communicate(timeout=60)
    assert proc.returncode == 130, log
    assert not [name for name, pid in pids.items() if alive(pid)]


def test_bad_option_is_a_clear_error(tmp_path):
    result = subprocess.run(["bash", str(SCRIPT), "--training", "two"], capture_output=True, text=True,
                            timeout=30)
    assert result.returncode == 2
    assert "--training must be a whole number, got 'two'" in result.stderr
