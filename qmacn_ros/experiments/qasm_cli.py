"""qmacn-qasm: print an actor or critic circuit, parameters and one input bound, as OpenQASM 2.0.

    qmacn-qasm --config config/default.yaml [--checkpoint run/ckpt.pt] --role actor --uav 0 \\
               --input "0.1,0.2,..." [--expectations] [--no-measure]
    qmacn-qasm --config config/scale16.yaml --stats

The input is the network's (normalised) input vector: obs_dim = 2 + M + 1 values for an actor,
state_dim = 2 M N for the critic (with ``training.critic_input: uav_summary`` the summary's M (1 + H)
values), with M UAVs and N users from the profile's env section. --stats prints instead, as JSON, each
network's qubits, trainable parameters, re-uploading blocks, gates, two-qubit gates and depth of its
exported circuit (quantum/qasm.py ``circuit_stats``): the NISQ cost of the profile's scale.
Without --checkpoint the parameters are the seeded initial ones (--seed). --expectations also writes
the engine's exact, noise-free expectation values of the measured observables as one JSON line on
stderr, e.g. {"Z0": 0.12, ...}.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import torch

from qmacn_ros.experiments import network_cost
from qmacn_ros.quantum.config import QNNConfig
from qmacn_ros.quantum.networks import QuantumActor, QuantumCritic, QuantumNetwork
from qmacn_ros.quantum.qasm import exact_expectations, to_qasm
from qmacn_ros.schema import ConfigError, load_section


class CliError(Exception):
    """A bad argument or file: reported as 'qmacn-qasm: error: ...' with exit status 2."""


def network_dims(config_path: str) -> tuple[int, int, int]:
    """(n_uavs, obs_dim, critic input) of the profile at ``config_path`` (network_cost.network_dims)."""
    from qmacn_ros.env import EnvConfig
    from qmacn_ros.learning.config import TrainingConfig

    return network_cost.network_dims(load_section(config_path, "env", EnvConfig),
                                     load_section(config_path, "training", TrainingConfig))


def profile_stats(config_path: str) -> dict:
    """:func:`circuit_stats` of the profile's actor (one UAV's; all M are alike) and critic."""
    return {"profile": config_path, **network_cost.profile_network_stats(config_path)}


def parse_input(text: str, width: int) -> torch.Tensor:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError as exc:
        raise CliError(f"--input: expected comma-separated numbers, got {text!r}") from exc
    if len(values) != width:
        raise CliError(f"--input: the network takes {width} values, got {len(values)}")
    if not all(math.isfinite(v) for v in values):
        raise CliError("--input: values must be finite")
    return torch.tensor(values, dtype=torch.float64)


def load_parameters(net: QuantumNetwork, path: str, role: str, uav: int) -> None:
    from qmacn_ros.learning.checkpoint import load_checkpoint

    try:
        ckpt = load_checkpoint(Path(path))
    except ValueError as exc:
        raise CliError(f"--checkpoint: {exc}") from exc
    if ckpt.get("algo") != "qmacn":
        raise CliError(f"--checkpoint: {path} holds {ckpt.get('algo')!r} networks, not quantum (qmacn) ones")
    if role == "actor":
        actors = ckpt["actors"]
        if not isinstance(actors, list) or uav >= len(actors):
            raise CliError(f"--uav: the checkpoint has {len(actors)} actors, got --uav {uav}")
        state = actors[uav]
    else:
        state = ckpt["critic"]
        if "critic.weights" in state:  # a SummarizedCritic (training.critic_input: uav_summary)
            state = {"weights": state["critic.weights"]}
    try:
        net.load_state_dict(state)
    except (RuntimeError, TypeError, AttributeError) as exc:
        raise CliError(
            f"--checkpoint: its {role} does not fit {net.architecture()} from --config: {exc}"
        ) from exc


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="qmacn-qasm", description=__doc__.split("\n\n")[0])
    p.add_argument("--config", required=True, help="profile YAML (env, actor, critic sections)")
    p.add_argument("--checkpoint", help="checkpoint of a qmacn run (default: seeded initial parameters)")
    p.add_argument("--role", choices=("actor", "critic"), help="required unless --stats")
    p.add_argument("--uav", type=int, default=0, help="which UAV's actor (0-based, actor only)")
    p.add_argument("--input", help='comma-separated input vector, e.g. "0.1,0.5,..." (unless --stats)')
    p.add_argument("--stats", action="store_true",
                   help="JSON: each network's qubits, parameters, blocks, gates, two-qubit gates, depth")
    p.add_argument("--expectations", action="store_true", help="JSON line of <O> on stderr")
    p.add_argument("--no-measure", action="store_true", help="omit the final 'measure q -> c;'")
    p.add_argument("--seed", type=int, default=0, help="torch seed of the initial parameters")
    return p


def run(args: argparse.Namespace) -> tuple[str, dict[str, float] | None]:
    if not Path(args.config).is_file():
        raise CliError(f"--config: file not found: {args.config}")
    if args.stats:
        return json.dumps(profile_stats(args.config), indent=2) + "\n", None
    for name in ("role", "input"):
        if getattr(args, name) is None:
            raise CliError(f"--{name} is required (unless --stats)")
    n_uavs, obs_dim, critic_dim = network_dims(args.config)
    config = load_section(args.config, args.role, QNNConfig)
    torch.manual_seed(args.seed)
    if args.role == "actor":
        if not 0 <= args.uav < n_uavs:
            raise CliError(f"--uav: must be in [0, {n_uavs}) for this profile, got {args.uav}")
        net: QuantumNetwork = QuantumActor(config, obs_dim, 5)
    else:
        net = QuantumCritic(config, critic_dim)
    if args.checkpoint:
        load_parameters(net, args.checkpoint, args.role, args.uav)
    x = parse_input(args.input, net.input_dim)
    qasm = to_qasm(net, x, measure=not args.no_measure)
    if not args.expectations:
        return qasm, None
    return qasm, exact_expectations(net, x)


def _join_negative_input(argv: list[str]) -> list[str]:
    """'--input -0.5,...' -> '--input=-0.5,...' (argparse takes a leading '-' for an option)."""
    out: list[str] = []
    it = iter(argv)
    for a in it:
        if a == "--input":
            value = next(it, None)
            out.append(a if value is None else f"--input={value}")
        else:
            out.append(a)
    return out


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``qmacn-qasm``; returns the exit status."""
    args = build_parser().parse_args(_join_negative_input(sys.argv[1:] if argv is None else argv))
    try:
        qasm, values = run(args)
    except (CliError, ConfigError, ValueError) as exc:
        print(f"qmacn-qasm: error: {exc}", file=sys.stderr)
        return 2
    sys.stdout.write(qasm)
    if values is not None:
        print(json.dumps(values), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
