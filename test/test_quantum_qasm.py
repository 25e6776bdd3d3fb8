"""OpenQASM 2.0 export and qmacn-qasm: the exported circuit, run by PennyLane, gives the same <O>."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pennylane as qml
import pytest
import torch
import yaml

from qmacn_ros.experiments.qasm_cli import main
from qmacn_ros.quantum import QNNConfig, QuantumActor, QuantumCritic
from qmacn_ros.quantum.qasm import circuit_stats, exact_expectations, qasm_stats, to_qasm

_GATES = {"rx": qml.RX, "ry": qml.RY, "rz": qml.RZ, "u3": qml.U3, "u1": qml.PhaseShift, "h": qml.Hadamard}
_LINE = re.compile(r"^(\w+)(?:\(([^)]*)\))?\s+(q\[\d+\](?:,q\[\d+\])?);$")


def simulate_qasm(text: str, observables: list[str]) -> np.ndarray:
    """Run an OpenQASM 2.0 program of qelib1 gates on PennyLane default.qubit (independent parser)."""
    lines = [ln.strip() for ln in text.splitlines() if ln.strip() and not ln.startswith("//")]
    assert lines[0] == "OPENQASM 2.0;" and lines[1] == 'include "qelib1.inc";'
    n = int(re.fullmatch(r"qreg q\[(\d+)\];", lines[2]).group(1))
    ops = []
    for ln in lines[3:]:
        if ln.startswith(("creg", "measure")):
            continue
        m = _LINE.match(ln)
        assert m, ln
        name, args, wires = m.group(1), m.group(2), [int(w) for w in re.findall(r"\d+", m.group(3))]
        params = [float(a) for a in args.split(",")] if args else []
        ops.append((name, params, wires))

    @qml.qnode(qml.device("default.qubit", wires=n))
    def circuit():
        for name, params, wires in ops:
            if name == "cx":
                qml.CNOT(wires)
            elif name == "cz":
                qml.CZ(wires)
            else:
                _GATES[name](*params, wires=wires[0])
        return [
            qml.expval(qml.prod(*[qml.PauliZ(int(q)) for q in re.findall(r"Z(\d+)", o)])) for o in observables
        ]

    return np.asarray(circuit(), dtype=float)


@pytest.mark.parametrize(
    "cfg",
    [dict(qubits=4, layers=3), dict(qubits=3, layers=2, encoding="rz", entangler="cz"), dict(encoding="ry")],
)
def test_exported_actor_runs_to_the_same_expectations(cfg) -> None:
    torch.manual_seed(2)
    net = QuantumActor(QNNConfig(**cfg), 7, 5)
    x = torch.rand(7) * 2 - 1
    text = to_qasm(net, x)
    assert text.rstrip().endswith("measure q -> c;")
    names = net.observable_names()
    ref = simulate_qasm(text, names)
    engine = exact_expectations(net, x)
    np.testing.assert_allclose([engine[o] for o in names], ref, atol=1e-9)
    np.testing.assert_allclose(net.expectations(x).detach().numpy(), ref, atol=1e-5)


def test_cu3_decomposition_keeps_the_control_phase() -> None:
    # a CU3 with phi + lambda far from 0 on a control in superposition: the phase is observable
    net = QuantumCritic(QNNConfig(qubits=2, layers=1, encoding="ry"), 2)
    w = torch.zeros(1, 3, 3)
    w[0, 2] = torch.tensor([0.7, 1.9, 0.8])  # the CU3 angles
    net.set_flat_parameters(w.reshape(-1))
    x = torch.tensor([0.5, 0.3])
    ref = simulate_qasm(to_qasm(net, x), ["Z0"])
    assert exact_expectations(net, x)["Z0"] == pytest.approx(ref[0], abs=1e-9)


def write_checkpoint(path: Path, actors, critic, algo: str = "qmacn") -> None:
    body = {"format": 1, "algo": algo, "actors": [a.state_dict() for a in actors],
            "critic": critic.state_dict(), "config": {}, "progress": {}}
    torch.save(body, path)


def test_cli_with_checkpoint_prints_qasm_and_expectations(tmp_path: Path, capsys) -> None:
    cfg_path = Path(__file__).resolve().parents[1] / "config" / "default.yaml"
    from qmacn_ros.schema import load_section

    actor_cfg = load_section(cfg_path, "actor", QNNConfig)
    critic_cfg = load_section(cfg_path, "critic", QNNConfig)
    from qmacn_ros.experiments.qasm_cli import network_dims

    n_uavs, obs_dim, state_dim = network_dims(str(cfg_path))
    assert obs_dim == 2 + n_uavs + 1
    torch.manual_seed(5)
    actors = [QuantumActor(actor_cfg, obs_dim, 5) for _ in range(n_uavs)]
    critic = QuantumCritic(critic_cfg, state_dim)
    ckpt = tmp_path / "run.pt"
    write_checkpoint(ckpt, actors, critic)

    x = np.linspace(-0.9, 0.9, obs_dim)
    argv = ["--config", str(cfg_path), "--checkpoint", str(ckpt), "--role", "actor", "--uav", "2",
            "--input", ",".join(map(str, x)), "--expectations"]
    assert main(argv) == 0
    out, err = capsys.readouterr()
    values = json.loads(err.strip().splitlines()[-1])
    assert list(values) == actors[2].observable_names()
    ref = simulate_qasm(out, list(values))
    np.testing.assert_allclose(list(values.values()), ref, atol=1e-9)
    np.testing.assert_allclose(actors[2].expectations(torch.tensor(x, dtype=torch.float32)).detach(), ref,
                               atol=1e-5)
    assert not np.allclose(actors[1].expectations(torch.tensor(x, dtype=torch.float32)).detach(), ref)

    s = np.random.default_rng(0).uniform(0, 1, state_dim)
    argv = ["--config", str(cfg_path), "--checkpoint", str(ckpt), "--role", "critic", "--no-measure",
            "--input", ",".join(map(str, s)), "--expectations"]
    assert main(argv) == 0
    out, err = capsys.readouterr()
    assert "measure q" not in out
    expected = float(critic.expectations(torch.tensor(s).float())[0].detach())
    assert json.loads(err)["Z0"] == pytest.approx(expected, abs=1e-5)


def test_cli_errors_name_the_problem(tmp_path: Path, capsys) -> None:
    cfg_path = str(Path(__file__).resolve().parents[1] / "config" / "default.yaml")
    base = ["--config", cfg_path, "--role", "actor"]
    cases = [
        ([*base, "--input", "1,2,3"], "takes 7 values, got 3"),
        ([*base, "--input", "1,2,x,4,5,6,7"], "comma-separated numbers"),
        ([*base, "--input", "1,2,nan,4,5,6,7"], "finite"),
        ([*base, "--uav", "9", "--input", "1,2,3,4,5,6,7"], "--uav"),
        (["--config", str(tmp_path / "none.yaml"), "--role", "critic", "--input", "1"], "not found"),
        ([*base, "--checkpoint", str(tmp_path / "missing.pt"), "--input", "1,2,3,4,5,6,7"], "--checkpoint"),
    ]
    bad_cfg = tmp_path / "bad.yaml"
    bad_cfg.write_text("actor:\n  qubits: 0\n")
    cases.append((["--config", str(bad_cfg), "--role", "actor", "--input", "1,2,3,4,5,6,7"], "actor.qubits"))
    wrong = tmp_path / "wrong.pt"
    small = QNNConfig(qubits=2, layers=1)
    write_checkpoint(wrong, [QuantumActor(small, 7, 3)] * 4, QuantumCritic(small, 200))
    cases.append(([*base, "--checkpoint", str(wrong), "--input", "1,2,3,4,5,6,7"], "does not fit"))
    for argv, message in cases:
        assert main(argv) == 2, argv
        assert message in capsys.readouterr().err, argv


def test_qasm_stats_of_a_hand_written_program() -> None:
    program = "\n".join([
        "OPENQASM 2.0;", 'include "qelib1.inc";', "qreg q[3];", "creg c[3];", "// a comment q[0];",
        "h q[0];", "h q[1];", "cx q[0],q[1];", "rx(0.5) q[2];", "cz q[1],q[2];", "u3(1,2,3) q[0];",
        "measure q -> c;",
    ])
    # layers: h0 h1 rx2 | cx01 | cz12, u3 0  -> depth 3
    assert qasm_stats(program) == {"gates": 6, "two_qubit_gates": 2, "depth": 3}


@pytest.mark.parametrize(("entangler", "gates_per_pair", "depth_per_block"), [("cu3", 6, 22), ("cnot", 1, 6)])
def test_circuit_stats_count_the_ansatz(entangler, gates_per_pair, depth_per_block) -> None:
    # 4 qubits, ring (0,1) (1,2) (2,3) (3,0): per block 4 encodings + 4 U3 + 4 ring gates. CU3 is written
    # as u1 c; u1 t; cx; u3 t; cx; u3 t: its target chain makes 2 + 4 x 5 = 22 layers a block (the
    # ring returns to qubit 0), the CNOT ring 2 + 4 = 6
    net = QuantumActor(QNNConfig(qubits=4, layers=3, entangler=entangler), 7, 5)
    stats = circuit_stats(net)
    blocks = 3 * 2
    assert stats == {"qubits": 4, "parameters": net.num_parameters(), "blocks": blocks,
                     "gates": blocks * (8 + 4 * gates_per_pair),
                     "two_qubit_gates": blocks * 4 * (2 if entangler == "cu3" else 1),
                     "depth": blocks * depth_per_block}


def test_cli_stats_report_both_networks_of_the_profile(tmp_path: Path, capsys) -> None:
    default = Path(__file__).resolve().parents[1] / "config" / "default.yaml"
    assert main(["--config", str(default), "--stats"]) == 0
    stats = json.loads(capsys.readouterr().out)
    assert stats["n_uavs"] == 4
    assert stats["actor"]["parameters"] == 144 and stats["actor"]["blocks"] == 6
    assert stats["critic"]["blocks"] == 50 and stats["critic"]["parameters"] == 50 * 8 * 3
    assert stats["critic"]["two_qubit_gates"] == 50 * 4 * 2
    # the summary critic input: M (1 + H) = 4 x 4 values, 4 chunks of 4 qubits, 1 layer
    profile = yaml.safe_load(default.read_text())
    profile["training"]["critic_input"] = "uav_summary"
    summary = tmp_path / "summary.yaml"
    summary.write_text(yaml.safe_dump(profile))
    assert main(["--config", str(summary), "--stats"]) == 0
    assert json.loads(capsys.readouterr().out)["critic"]["blocks"] == 4
    assert main(["--config", str(default), "--role", "actor"]) == 2
    assert "--input is required" in capsys.readouterr().err
