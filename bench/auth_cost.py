"""CPU cost of the fleet's message authentication per lockstep step (qmacn_ros/fleet/auth.py).

Times, on real ``qmacn_msgs`` messages of the default profile (4 UAVs, 25 users), each operation the
nodes add per step: the sim signs M observations and checks M moves (HMAC-SHA256) and, in training,
signs one experience (HMAC); each agent checks its observation and signs its move (HMAC); the learner
checks the experience (HMAC); for comparison, what Ed25519 on the experience would cost (its first
version). Reports CPU microseconds per operation (the fastest of repeated batches) and per
step, summed over all processes and on the sim's critical path, against the fleet's step time in
``bench/results/fleet_rate.json`` when present. Whole-fleet steps/s with and without authentication are
the ``+ auth`` rows of ``bench/fleet_rate.py``; on a loaded 2-core machine their run-to-run spread is far
larger than this cost, which is why it is also measured here directly.

    python bench/auth_cost.py      (after ``source scripts/env.sh``)

Prints a table and writes ``bench/results/auth_cost.json``.
"""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path

import numpy as np

from qmacn_ros.fleet import auth, key_files, signing

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results" / "auth_cost.json"
N_UAVS, N_USERS, OBS_DIM = 4, 25, 2 + 4 + 1


def _messages():
    from builtin_interfaces.msg import Time

    from qmacn_ros.nodes import convert

    rng = np.random.default_rng(0)
    stamp = Time()
    obs = [convert.observation_msg(stamp, 3, 17, m, rng.random(OBS_DIM) * 1000, True, True, 0.1)
           for m in range(N_UAVS)]
    moves = [convert.move_msg(stamp, 3, 17, m, 2, 5, rng.random(5).astype(np.float32), False)
             for m in range(N_UAVS)]
    state = rng.random(2 * N_UAVS * N_USERS)
    o = rng.random((N_UAVS, OBS_DIM))
    exp = convert.experience_msg(stamp, 3, 17, state, o, np.arange(N_UAVS) % 5, 0.5, state, o, False, False)
    return obs, moves, exp


def _time_us(fn, n: int = 2000, batches: int = 7) -> float:
    """The fastest over ``batches`` of the mean CPU time of ``fn()`` in microseconds (this process's CPU
    time, not wall time: other processes on the cores do not count; the fastest batch is the least
    disturbed by cache and frequency effects)."""
    out = []
    for _ in range(batches):
        t = time.process_time()
        for _ in range(n):
            fn()
        out.append((time.process_time() - t) / n * 1e6)
    return min(out)


def main() -> int:
    obs, moves, exp = _messages()
    with tempfile.TemporaryDirectory() as tmp:
        key_files.make_keys(tmp, N_UAVS)
        sim = auth.sim_auth(True, tmp, N_UAVS)
        agents = [auth.agent_auth(True, tmp, m) for m in range(N_UAVS)]
        learner = auth.learner_auth(True, tmp, N_UAVS)
    for m in range(N_UAVS):
        sim.sign_observation(obs[m])
        agents[m].sign_move(moves[m])
    sim.sign_experience(exp)
    assert all(a.accept_observation(o) for a, o in zip(agents, obs, strict=True))
    assert all(sim.accept_move(mv) for mv in moves) and learner.accept_experience(exp)
    from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey

    ed_key = Ed25519PrivateKey.generate()
    ed_pub, exp_bytes = ed_key.public_key(), signing.experience_bytes(exp, sim.stamp())
    ed_sig = ed_key.sign(exp_bytes)
    ops = {
        "sim: sign observation (HMAC)": _time_us(lambda: sim.sign_observation(obs[0])),
        "sim: check move (HMAC)": _time_us(lambda: sim.accept_move(moves[0])),
        "sim: sign experience (HMAC)": _time_us(lambda: sim.sign_experience(exp)),
        "agent: check observation (HMAC)": _time_us(lambda: agents[0].accept_observation(obs[0])),
        "agent: sign move (HMAC)": _time_us(lambda: agents[0].sign_move(moves[0])),
        "learner: check experience (HMAC)": _time_us(lambda: learner.accept_experience(exp)),
        "(Ed25519 sign of an experience, not used)": _time_us(
            lambda: ed_key.sign(signing.experience_bytes(exp, sim.stamp())), n=300),
        "(Ed25519 check of an experience, not used)": _time_us(lambda: ed_pub.verify(ed_sig, exp_bytes),
                                                              n=300),
    }
    sim_inference = N_UAVS * (ops["sim: sign observation (HMAC)"] + ops["sim: check move (HMAC)"])
    agent_each = ops["agent: check observation (HMAC)"] + ops["agent: sign move (HMAC)"]
    # critical path of a step: the sim's work plus one agent's answer (the agents answer in parallel)
    per_step = {
        "inference": {"all_processes_us": sim_inference + N_UAVS * agent_each,
                      "critical_path_us": sim_inference + agent_each},
        "training": {"all_processes_us": sim_inference + N_UAVS * agent_each
                     + ops["sim: sign experience (HMAC)"] + ops["learner: check experience (HMAC)"],
                     "critical_path_us": sim_inference + agent_each},  # experiences follow the next obs
    }
    fleet = {}
    rate = ROOT / "bench" / "results" / "fleet_rate.json"
    if rate.exists():
        rows = {(r["name"], r["executor"]): r for r in json.loads(rate.read_text())["rows"]}
        for mode, name in (("inference", "fleet inference"), ("training", "fleet training")):
            r = rows.get((name, "events"))
            if r and r["steps_per_s"] > 0:
                step_us = 1e6 / r["steps_per_s"]
                fleet[mode] = {"step_us": step_us, "steps_per_s": r["steps_per_s"],
                               "critical_share": per_step[mode]["critical_path_us"] / step_us,
                               "all_share": per_step[mode]["all_processes_us"] / step_us}
    for name, us in ops.items():
        print(f"{name:<40} {us:8.1f} us")
    for mode, d in per_step.items():
        extra = ""
        if mode in fleet:
            f = fleet[mode]
            extra = (f"; step {f['step_us']:.0f} us ({f['steps_per_s']:.0f} steps/s, fleet_rate.json): "
                     f"{100 * f['critical_share']:.1f} % on the critical path, "
                     f"{100 * f['all_share']:.1f} % of all CPU time if the step were CPU-bound")
        print(f"per {mode} step: {d['all_processes_us']:.1f} us over all processes, "
              f"{d['critical_path_us']:.1f} us on the sim's critical path{extra}")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps({"n_uavs": N_UAVS, "n_users": N_USERS, "ops_us": ops, "per_step": per_step,
                                   "fleet": fleet}, indent=2) + "\n")
    print(f"wrote {RESULTS.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
