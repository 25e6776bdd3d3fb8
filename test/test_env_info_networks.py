"""qmacn-env-info reports the networks' cost of a profile at its scale (#27 item 4): the numbers of
qmacn-qasm --stats, and for the scale16 profile the counts derived by hand from the ansatz."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from qmacn_ros.experiments import qasm_cli
from qmacn_ros.experiments.env_info_cli import main as env_info

ROOT = Path(__file__).resolve().parents[1]


def _env_info(capsys, *args: str) -> dict:
    assert env_info([*args, "--json", "--seeds", "1"]) == 0
    return json.loads(capsys.readouterr().out)["networks"]


def _qasm_stats(capsys, profile: Path) -> dict:
    assert qasm_cli.main(["--config", str(profile), "--stats"]) == 0
    stats = json.loads(capsys.readouterr().out)
    return {"actor": stats["actor"], "critic": stats["critic"]}


def _by_hand(blocks: int) -> dict:
    """4 qubits, CU3 ring: per block 4 U3 + 4 encodings + 4 CU3 (2 cx + 4 one-qubit gates each),
    24 parameters, 8 two-qubit gates, 22 layers (docs/quantum.md "Network cost of a profile")."""
    return {"qubits": 4, "parameters": 24 * blocks, "blocks": blocks, "gates": 32 * blocks,
            "two_qubit_gates": 8 * blocks, "depth": 22 * blocks}


@pytest.mark.parametrize("profile, uavs, users", [("default", 4, 25), ("scale16", 16, 100)])
def test_env_info_networks_are_qasm_stats(capsys, profile, uavs, users):
    path = ROOT / "config" / f"{profile}.yaml"
    networks = _env_info(capsys, "--config", str(path))
    assert networks == _qasm_stats(capsys, path)
    obs_chunks, state_chunks = math.ceil((2 + uavs + 1) / 4), 2 * uavs * users // 4
    assert networks == {"actor": _by_hand(3 * obs_chunks), "critic": _by_hand(state_chunks)}


def test_env_info_networks_follow_the_scale_flags_and_the_text_output(capsys):
    networks = _env_info(capsys, "--config", str(ROOT / "config" / "default.yaml"), "--uavs", "8",
                         "--users", "10")
    assert networks["critic"] == _by_hand(2 * 8 * 10 // 4) and networks["actor"] == _by_hand(3 * 3)
    assert env_info(["--config", str(ROOT / "config" / "default.yaml"), "--seeds", "1"]) == 0
    out = capsys.readouterr().out
    assert "critic network" in out and "two_qubit_gates 400" in out and "depth 1100" in out
