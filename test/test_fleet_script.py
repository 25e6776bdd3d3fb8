"""scripts/fleet.sh as a user runs it: separate processes, a short run, no orphans on failure or Ctrl-C."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
import yaml

from qmacn_ros.interface.profile import SOURCE_PROFILE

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


def interruptible() -> None:
    """In the child before exec: SIGINT and SIGQUIT at their defaults. A job started in the background of a
    non-interactive shell (``nohup cmd &``, some CI runners) inherits them ignored, and bash cannot trap a
    signal that was ignored when it started: the script would then never see the test's Ctrl-C."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGQUIT, signal.SIG_DFL)


def launch(out: Path, *args: str, path_prefix: Path | None = None, timeout_s: int = 150) -> subprocess.Popen:
    env = {k: v for k, v in os.environ.items() if not k.startswith("ROS_")}
    if path_prefix is not None:
        env["PATH"] = f"{path_prefix}:{env['PATH']}"
    # a process per agent, as these tests' names expect (fleet.sh's default K depends on the cores; a
    # test's own --agents-per-process comes later and wins)
    return subprocess.Popen(["bash", str(SCRIPT), "--out", str(out), "--timeout", str(timeout_s),
                             "--agents-per-process", "1", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env,
                            start_new_session=True, preexec_fn=interruptible)


def run_to_end(reaper: list, out: Path, *args: str, timeout_s: int = 150) -> str:
    """Run the script to its end (exit 0 asserted) with a watchdog ``timeout_s``; its output."""
    proc = launch(out, *args, timeout_s=timeout_s)
    reaper.append(proc)
    log, _ = proc.communicate(timeout=timeout_s + 20)
    assert proc.returncode == 0, log
    return log


def wait_for_children(proc: subprocess.Popen, out: Path, n: int, timeout_s: float = 60.0) -> dict[str, int]:
    deadline = time.monotonic() + timeout_s
    while len(children(out)) < n:
        assert proc.poll() is None, proc.communicate()[0]
        assert time.monotonic() < deadline, "the script did not start its processes"
        time.sleep(0.1)
    return children(out)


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


@pytest.mark.processes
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


@pytest.mark.processes
def test_a_dying_agent_stops_the_fleet_without_respawns(tmp_path, reaper):
    """Without a ros2 command: the installed executables."""
    out = tmp_path / "run"
    proc = launch(out, "--no-record", "--training", "1", "--inference", "0", "--max-respawns", "0")
    reaper.append(proc)
    pids = wait_for_children(proc, out, 6)
    os.kill(pids["agent_2"], signal.SIGKILL)
    log, _ = proc.communicate(timeout=60)
    assert proc.returncode == 1, log
    assert "executables: /" in log and "FAILED: agent_2 exited" in log
    assert not [name for name, pid in pids.items() if alive(pid)]


@pytest.mark.processes
def test_a_node_that_refuses_its_configuration_fails_the_run_without_restarts(tmp_path, reaper):
    """Exit status 2 (a configuration error) is final: a restart would fail the same way. Here the learner
    refuses a replay buffer the machine cannot hold (a billion transitions, all of which the run's
    million training episodes could fill: the buffer is sized from --training, learning/replay_memory.py)."""
    profile = yaml.safe_load(SOURCE_PROFILE.read_text())
    profile["training"]["buffer_capacity"] = 1_000_000_000
    (tmp_path / "huge_buffer.yaml").write_text(yaml.safe_dump(profile))
    out = tmp_path / "run"
    proc = launch(out, "--no-record", "--profile", str(tmp_path / "huge_buffer.yaml"),
                  "--training", "1000000", "--inference", "0", "--max-respawns", "3")
    reaper.append(proc)
    log, _ = proc.communicate(timeout=170)
    assert proc.returncode == 2, log
    assert "FAILED: learner refused its configuration (status 2)" in log
    assert "training.buffer_capacity" in log and "more than the memory available" in log
    assert "CRASHED" not in log and not (out / "restarts").exists()
    assert not [name for name, pid in children(out).items() if alive(pid)]


@pytest.mark.processes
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


def recorded_moves(bag: Path) -> list[tuple]:
    """Every recorded move as (episode, step, uav, action, version, probabilities, explored), sorted."""
    from qmacn_ros.bag.reader import read_bag

    contents = read_bag(bag)
    moves = [contents.decode(m) for m in contents.messages if m.msgtype == "qmacn_msgs/msg/Move"]
    return sorted((int(m.episode), int(m.step), int(m.uav_id), int(m.action), int(m.policy_version),
                   bytes(memoryview(m.action_probabilities)), bool(m.explored)) for m in moves)


@pytest.mark.processes
def test_one_seed_gives_one_run_and_every_step_is_in_the_bag(tmp_path, reaper):
    """#12: two runs of 50 training episodes (+2 inference) at full speed with one seed: the same
    per-episode results and move streams; every observation, move, state and experience recorded."""
    results = []
    for run in ("a", "b"):
        out = tmp_path / run
        log = run_to_end(reaper, out, "--training", "50", "--inference", "2", "--max-steps", "6",
                         "--seed", "3", "--move-timeout", "5", timeout_s=280)
        assert "every step recorded, every episode matches the live metrics" in log
        report = (out / "analysis" / "report.txt").read_text()
        for kind, n in (("Observation", 52 * 6 * 4), ("Move", 52 * 6 * 4), ("UavState", 52 * 7 * 4),
                        ("UserStates", 52 * 7), ("Experience", 50 * 6)):
            assert f"  {kind}: {n} of {n} expected\n" in report, report
        summary = json.loads((out / "summary.json").read_text())
        assert summary["episodes"] == 52 and summary["move_timeouts"] == 0 and summary["sync_timeouts"] == 0
        results.append((summary["per_episode"], recorded_moves(out / "bag")))
    (episodes_a, moves_a), (episodes_b, moves_b) = results
    assert episodes_a == episodes_b
    # v1 at start; learning starts at 180 transitions (30 episodes of 6 steps), then one version per
    # episode: episode e plays exactly what the learner published after episode e - 1
    assert [e["policy_version"] for e in episodes_a] == [1] * 30 + list(range(2, 23)) + [22]
    assert moves_a == moves_b and len(moves_a) == 52 * 6 * 4
    # each episode is played by one parameter version, the learner's after the episode before
    for e in range(52):
        assert len({m[4] for m in moves_a if m[0] == e}) == 1


def wait_for(predicate, proc: subprocess.Popen, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        assert proc.poll() is None, f"the script ended before {what}: {proc.communicate()[0]}"
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.1)


def sim_episodes(out: Path) -> int:
    log = out / "logs" / "sim.log"
    return log.read_text().count("] [sim]: episode ") if log.exists() else 0


@pytest.mark.processes
def test_crashed_recorder_learner_and_agent_are_restarted_and_the_run_finishes(tmp_path, reaper):
    """#12: SIGKILL the recorder, then the learner, then an agent, each while the fleet runs: every one is
    restarted, the run plays every episode and exits 0, and the restarts are in the summary and logs."""
    out = tmp_path / "run"
    proc = launch(out, "--training", "16", "--inference", "1", "--max-steps", "60", "--move-timeout", "0.2",
                  "--respawn-delay", "1", timeout_s=280)
    reaper.append(proc)
    killed = {}
    for name, after in (("recorder", 1), ("learner", 6), ("agent_1", None)):
        if after is not None:
            wait_for(lambda after=after: sim_episodes(out) >= after, proc, 120, f"episode {after}")
        pid = children(out)[name]
        os.kill(pid, signal.SIGKILL)
        killed[name] = pid
        wait_for(lambda name=name, pid=pid: children(out).get(name, pid) != pid, proc, 60,
                 f"the restart of {name}")
        time.sleep(3.0)  # let it come up before the next fault
    log, _ = proc.communicate(timeout=280)
    assert proc.returncode == 0, log
    summary = json.loads((out / "summary.json").read_text())
    assert summary["episodes"] == 17 and summary["steps"] == 17 * 60
    restarts = [line.split()[0] for line in (out / "restarts").read_text().splitlines()]
    assert restarts == ["recorder", "learner", "agent_1"]
    assert "restarts (process, exit status, UTC time" in log
    for name in restarts:
        assert f"CRASHED: {name} exited (status" in log and f"RESTARTED: {name} (restart 1" in log
        assert "---- restart 1 of " + name in (out / "logs" / f"{name}.log").read_text()
    assert summary["restarts_seen"].get("learner") == 1 and summary["restarts_seen"].get("recorder") == 1
    assert "resumed from" in (out / "logs" / "learner.log").read_text()  # from its checkpoint
    assert len(list((out / "bag").glob("bag_*.mcap"))) >= 2  # the restarted recorder: a new file
    assert "recording" in (out / "logs" / "recorder.log").read_text()
    assert "reports gaps, as expected after the recorder's restart" in log or "every step recorded" in log
    assert not [name for name, pid in children(out).items() if alive(pid)]
    assert not [pid for pid in killed.values() if alive(pid)]
