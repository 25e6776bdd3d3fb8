"""``qmacn-hardware cost``: a profile's actor and critic on hardware terms (docs/quantum.md, that section).

Counts, for a profile's networks (random weights: the gate counts do not depend on them beyond the
transpiler's simplifications):

* **per decision**: one actor inference is 1 circuit execution of S shots; its observables (Z0..Z3,
  Z0Z1) are all Pauli-Z products, so one set of computational-basis bitstrings estimates them all;
  a fleet step takes M of them (one per UAV);
* **per training update round** (Algorithm 1 lines 13-17, the profile's ``update_scheme``; per_agent:
  for each of the M UAVs its own mini-batch of |B|): the critic's V(s) and V(s') (2|B| executions),
  its parameter-shift gradient (|B| x K_c shifted circuits, K_c = ``len(ShiftPlan)``: 2 per U3 angle
  and CU3 phi/lambda, 4 per CU3 theta), the actor's log pi(a|o) (|B|) and its parameter-shift gradient
  (|B| x K_a); joint: one mini-batch, one critic step, M actor steps.

Device time = executions x S x (circuit duration + the device's repetition delay); the duration is
the critical path of the transpiled circuit with the device's reported gate and readout durations
(quantum/devices/cost.py). Classical processing, compilation and queueing are not counted.
"""

from __future__ import annotations

from pathlib import Path

import torch

from qmacn_ros.env import N_ACTIONS
from qmacn_ros.experiments.hardware_config import HardwareCostConfig
from qmacn_ros.interface.profile import load_config
from qmacn_ros.learning.critic_input import critic_input_dim
from qmacn_ros.quantum import QuantumActor, QuantumCritic
from qmacn_ros.quantum.devices import compile_for_device, fake_backend, network_circuit
from qmacn_ros.quantum.devices.cost import circuit_cost
from qmacn_ros.quantum.param_shift import ShiftPlan

BEGIN, END = "<!-- qmacn-hardware cost: begin -->", "<!-- qmacn-hardware cost: end -->"


def executions(config: HardwareCostConfig) -> tuple[dict, dict]:
    """Executions per decision, fleet step and update round for actor and critic, and the shapes."""
    project = load_config(config.profile)
    env, tc = project.env, project.training
    with torch.random.fork_rng():
        torch.manual_seed(config.seed)
        actor = QuantumActor(project.actor, env.obs_dim, N_ACTIONS)
        critic = QuantumCritic(project.critic, critic_input_dim(tc.critic_input, env.world.n_uavs,
                                                                env.state_dim, tc.critic_summary_bins))
    m, b = env.world.n_uavs, tc.batch_size
    k_a, k_c = len(ShiftPlan(actor.ansatz)), len(ShiftPlan(critic.ansatz))
    rounds = m if tc.update_scheme == "per_agent" else 1
    actor_steps = m  # per_agent: one actor step per mini-batch; joint: every actor on the one batch
    update = {"critic": rounds * (2 * b + b * k_c), "actor": actor_steps * (b + b * k_a)}
    shape = {
        "profile": config.profile, "n_uavs": m, "batch_size": b, "update_scheme": tc.update_scheme,
        "updates_per_episode": tc.updates_per_episode, "steps_per_episode": env.steps_per_episode,
        "actor_parameters": actor.num_parameters(), "critic_parameters": critic.num_parameters(),
        "actor_shifted_circuits": k_a, "critic_shifted_circuits": k_c,
        "per_decision": {"actor": 1}, "per_fleet_step": {"actor": m}, "per_update_round": update,
    }
    return shape, {"actor": actor, "critic": critic}


def study(config: HardwareCostConfig) -> dict:
    """The cost JSON: per device, each network's circuit cost and the totals per decision and update."""
    shape, nets = executions(config)
    s = config.shots
    devices = []
    for name in config.devices:
        backend = fake_backend(name)
        level = config.optimization_level
        costs = {kind: circuit_cost(compile_for_device(network_circuit(net), backend, level, config.seed,
                                                       idle_noise=False, noise=False))
                 for kind, net in nets.items()}
        units = {}
        for unit in ("per_decision", "per_fleet_step", "per_update_round"):
            counts = shape[unit]
            units[unit] = {
                "executions": sum(counts.values()),
                "shots": s * sum(counts.values()),
                "two_qubit_gates_per_shot_sum": sum(n * costs[k].two_qubit_gates for k, n in counts.items()),
                "circuit_time_s": sum(n * s * costs[k].duration_s for k, n in counts.items()),
                "device_time_s": sum(n * s * (costs[k].duration_s + costs[k].rep_delay_s)
                                     for k, n in counts.items()),
            }
        circuits = {k: c.as_dict() for k, c in costs.items()}
        devices.append({"device": name, "circuits": circuits, "totals": units})
    return {"config": {"shots": s, "optimization_level": config.optimization_level, "seed": config.seed},
            "counts": shape, "devices": devices}


def _time(seconds: float) -> str:
    if seconds >= 3600:
        return f"{seconds / 3600:.1f} h"
    if seconds >= 1:
        return f"{seconds:.2f} s"
    return f"{seconds * 1e3:.2f} ms" if seconds >= 1e-3 else f"{seconds * 1e6:.1f} µs"


def markdown(result: dict) -> str:
    """The generated section body (between BEGIN and END in docs/quantum.md)."""
    c, s = result["counts"], result["config"]["shots"]
    lines = [
        f"Generated by `qmacn-hardware cost` (config/hardware.yaml `cost`: profile `{c['profile']}`, "
        f"S = {s} shots per execution, transpiler level {result['config']['optimization_level']}, seed "
        f"{result['config']['seed']}); JSON: docs/results/hardware/cost.json.",
        "",
        "| device | network | qubits | depth | 2q gates | 2q depth | 1q pulses (sx, x) | rz (virtual) | "
        "circuit time (critical path, readout incl.) | readout |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for d in result["devices"]:
        for kind, cc in d["circuits"].items():
            lines.append(
                f"| {d['device']} ({cc['processor']}, {cc['two_qubit_gate']}) | {kind} | "
                f"{cc['qubits_used']} | {cc['depth']} | {cc['two_qubit_gates']} | {cc['two_qubit_depth']} | "
                f"{cc['one_qubit_pulses']} | {cc['virtual_rz']} | {_time(cc['duration_s'])} | "
                f"{_time(cc['readout_s'])} |")
    lines += [
        "",
        "Executions: per decision 1 (one actor; its 5 Z-products from one set of bitstrings), per fleet "
        f"step {c['n_uavs']}; per update round ({c['update_scheme']}, |B| = {c['batch_size']}): critic "
        f"{c['per_update_round']['critic']:,} (V(s), V(s') and {c['critic_shifted_circuits']} shifted "
        f"circuits per sample for its {c['critic_parameters']} parameters), actors "
        f"{c['per_update_round']['actor']:,} "
        f"(log π and {c['actor_shifted_circuits']} shifted circuits per sample for {c['actor_parameters']} "
        "parameters). Device time "
        "= executions × S × (circuit time + the device's repetition delay of "
        f"{_time(result['devices'][0]['circuits']['actor']['rep_delay_s'])}).",
        "",
        "| device | unit | executions | shots | 2q gates per shot, summed | circuit time | "
        "device time (with rep. delay) |",
        "|---|---|---|---|---|---|---|",
    ]
    names = {"per_decision": "decision (1 actor)", "per_fleet_step": "fleet step (M actors)",
             "per_update_round": "update round (critic + actors, parameter shift)"}
    for d in result["devices"]:
        for unit, t in d["totals"].items():
            lines.append(f"| {d['device']} | {names[unit]} | {t['executions']:,} | {t['shots']:,} | "
                         f"{t['two_qubit_gates_per_shot_sum']:,} | {_time(t['circuit_time_s'])} | "
                         f"{_time(t['device_time_s'])} |")
    return "\n".join(lines)


def write_section(doc: Path, body: str) -> None:
    """Replace the text between BEGIN and END in ``doc`` (both markers must be there) by ``body``."""
    text = doc.read_text()
    if BEGIN not in text or END not in text:
        raise ValueError(f"{doc}: needs the markers {BEGIN} and {END}")
    head, rest = text.split(BEGIN, 1)
    doc.write_text(f"{head}{BEGIN}\n{body}\n{END}{rest.split(END, 1)[1]}")


__all__ = ["BEGIN", "END", "executions", "markdown", "study", "write_section"]
