"""``qmacn-hardware cost``: profiles' actors and critics on hardware terms (docs/quantum.md, that section).

Counts, for each configured profile's networks (config/default.yaml, config/scale16.yaml; random
weights: the gate counts do not depend on them beyond the transpiler's simplifications):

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


def executions(config: HardwareCostConfig, profile: str) -> tuple[dict, dict]:
    """Executions per decision, fleet step and update round of ``profile``'s actor and critic, and
    their shapes."""
    project = load_config(profile)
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
        "profile": profile, "n_uavs": m, "batch_size": b, "update_scheme": tc.update_scheme,
        "updates_per_episode": tc.updates_per_episode, "steps_per_episode": env.steps_per_episode,
        "actor_parameters": actor.num_parameters(), "critic_parameters": critic.num_parameters(),
        "actor_shifted_circuits": k_a, "critic_shifted_circuits": k_c,
        "per_decision": {"actor": 1}, "per_fleet_step": {"actor": m}, "per_update_round": update,
    }
    return shape, {"actor": actor, "critic": critic}


def study(config: HardwareCostConfig) -> dict:
    """The cost JSON: per profile and device, each network's circuit cost and the totals per decision
    and update."""
    profiles = [profile_study(config, profile) for profile in config.profiles]
    return {"config": {"shots": config.shots, "optimization_level": config.optimization_level,
                       "seed": config.seed}, "profiles": profiles}


def profile_study(config: HardwareCostConfig, profile: str) -> dict:
    """One profile's counts and, per device, its circuits' costs and the totals."""
    shape, nets = executions(config, profile)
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
    return {"counts": shape, "devices": devices}


def _time(seconds: float) -> str:
    if seconds >= 1000 * 3600:   # the 16-UAV update round: hours and years of device time
        return f"{seconds / 3600:,.0f} h ({seconds / (3600 * 24 * 365.25):.1f} years)"
    if seconds >= 3600:
        return f"{seconds / 3600:.1f} h"
    if seconds >= 1:
        return f"{seconds:.2f} s"
    return f"{seconds * 1e3:.2f} ms" if seconds >= 1e-3 else f"{seconds * 1e6:.1f} µs"


def _label(counts: dict) -> str:
    return f"{Path(counts['profile']).stem} (M = {counts['n_uavs']})"


def markdown(result: dict) -> str:
    """The generated section body (between BEGIN and END in docs/quantum.md)."""
    cfg, s = result["config"], result["config"]["shots"]
    names = ", ".join(f"`{p['counts']['profile']}`" for p in result["profiles"])
    lines = [
        f"Generated by `qmacn-hardware cost` (config/hardware.yaml `cost`: profiles {names}, S = {s} shots "
        f"per execution, transpiler level {cfg['optimization_level']}, seed {cfg['seed']}); JSON: "
        "docs/results/hardware/cost.json.",
        "",
        "| profile | device | network | qubits | depth | 2q gates | 2q depth | 1q pulses (sx, x) | "
        "rz (virtual) | circuit time (critical path, readout incl.) | readout |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for p in result["profiles"]:
        for d in p["devices"]:
            for kind, cc in d["circuits"].items():
                lines.append(
                    f"| {_label(p['counts'])} | {d['device']} ({cc['processor']}, {cc['two_qubit_gate']}) | "
                    f"{kind} | {cc['qubits_used']} | {cc['depth']} | {cc['two_qubit_gates']} | "
                    f"{cc['two_qubit_depth']} | {cc['one_qubit_pulses']} | {cc['virtual_rz']} | "
                    f"{_time(cc['duration_s'])} | {_time(cc['readout_s'])} |")
    lines.append("")
    for p in result["profiles"]:
        c = p["counts"]
        lines.append(
            f"Executions, {_label(c)}: per decision 1 (one actor; its 5 Z-products from one set of "
            f"bitstrings), per fleet step {c['n_uavs']}; per update round ({c['update_scheme']}, |B| = "
            f"{c['batch_size']}): critic {c['per_update_round']['critic']:,} (V(s), V(s') and "
            f"{c['critic_shifted_circuits']:,} shifted circuits per sample for its "
            f"{c['critic_parameters']:,} parameters), actors {c['per_update_round']['actor']:,} (log π and "
            f"{c['actor_shifted_circuits']} shifted circuits per sample for {c['actor_parameters']} "
            "parameters).")
        lines.append("")
    delay = result["profiles"][0]["devices"][0]["circuits"]["actor"]["rep_delay_s"]
    lines += [
        "Device time = executions × S × (circuit time + the device's repetition delay of "
        f"{_time(delay)}).",
        "",
        "| profile | device | unit | executions | shots | 2q gates per shot, summed | circuit time | "
        "device time (with rep. delay) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    units = {"per_decision": "decision (1 actor)", "per_fleet_step": "fleet step (M actors)",
             "per_update_round": "update round (critic + actors, parameter shift)"}
    for p in result["profiles"]:
        for d in p["devices"]:
            for unit, t in d["totals"].items():
                lines.append(f"| {_label(p['counts'])} | {d['device']} | {units[unit]} | "
                             f"{t['executions']:,} | {t['shots']:,} | "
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


__all__ = ["BEGIN", "END", "executions", "markdown", "profile_study", "study", "write_section"]
