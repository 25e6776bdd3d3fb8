"""The opt-in readout error of the engine (QNNConfig.readout_error, quantum/readout.py)."""

from __future__ import annotations

import json

import pytest
import torch

from qmacn_ros.experiments import experiment_cli
from qmacn_ros.quantum import QNNConfig, QuantumActor
from qmacn_ros.quantum.readout import flip_bits
from qmacn_ros.schema import ConfigError, build


def _actor(**changes) -> QuantumActor:
    torch.manual_seed(0)
    return QuantumActor(QNNConfig(qubits=3, layers=2, precision="complex128", **changes), 5, 6)


def test_flip_bits_scales_every_z_product_by_one_minus_two_r_per_qubit():
    net, r = _actor(), 0.1
    x = torch.rand(4, 5, dtype=torch.float64)
    with torch.no_grad():
        clean = net.expectations(x).double()
        flipped = _actor(readout_error=r).expectations(x).double()
    weight = torch.tensor([len(w) for w in net.ansatz.observables], dtype=torch.float64)  # 1,1,1,2,2,3
    torch.testing.assert_close(flipped, clean * (1 - 2 * r) ** weight, atol=1e-6, rtol=0)
    assert (flipped - clean).abs().max() > 0.01


def test_flip_bits_keeps_probabilities_normalised_and_zero_is_the_identity():
    probs = torch.softmax(torch.randn(3, 8, dtype=torch.float64), dim=-1)
    out = flip_bits(probs, 0.2, 3)
    torch.testing.assert_close(out.sum(-1), torch.ones(3, dtype=torch.float64))
    assert flip_bits(probs, 0.0, 3) is probs
    torch.testing.assert_close(flip_bits(probs, 0.5, 3), torch.full_like(probs, 1 / 8))
    with pytest.raises(ValueError, match="readout error"):
        flip_bits(probs, 0.6, 3)


def test_readout_error_is_validated_and_off_by_default():
    assert QNNConfig().readout_error == 0.0
    with pytest.raises(ConfigError, match=r"actor\.readout_error"):
        build(QNNConfig, {"readout_error": 0.7}, "actor")
    assert not _actor(readout_error=0.01).fast_inference
    assert _actor().fast_inference


def test_parameter_shift_gradient_with_readout_error_matches_autograd():
    x = torch.rand(3, 5, dtype=torch.float64)
    grads = []
    for gradient in ("autograd", "parameter_shift"):
        net = _actor(readout_error=0.05, gradient=gradient, kernel="torch")
        net.expectations(x).pow(2).sum().backward()
        grads.append(net.weights.grad.clone())
    torch.testing.assert_close(grads[1], grads[0].to(grads[1].dtype), atol=1e-5, rtol=0)
    assert grads[0].abs().max() > 1e-3


def test_folders_written_before_readout_error_existed_are_continued(tmp_path):
    args = experiment_cli.parser().parse_args(["--config", "config/default.yaml", "--out", str(tmp_path),
                                               "--quick"])
    project = experiment_cli.resolve(args)
    old = json.loads(json.dumps(experiment_cli.config_dict(project)))
    for section in ("actor", "critic"):
        del old[section]["readout_error"]
    (tmp_path / "experiment.json").write_text(json.dumps({"config": old}))
    experiment_cli._check_folder(tmp_path, project)  # accepted, re-stamped with the key
    assert json.loads((tmp_path / "experiment.json").read_text())["config"]["actor"]["readout_error"] == 0.0
