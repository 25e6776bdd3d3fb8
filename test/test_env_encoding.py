"""The normalised "out of observation range" marker is a state of its own for the quantum actor (issue 14.2).

The actor encodes an input x as RX(input_scale * x) (docs/quantum.md). Gate fidelity by hand:
RX(a) = cos(a/2) I - i sin(a/2) X, so tr(RX(a)^dag RX(b)) / 2 = cos((b - a)/2) and the fidelity of the
two gates (up to a global phase) is cos^2((b - a)/2). With input_scale = pi, the in-range distances
d / D_th in [0, 1] take the angles [0, pi]; the marker -0.5 takes -pi/2, at angular distance pi/2 from both
ends of that arc: fidelity cos^2(pi/4) = 1/2 at d = 0 and d = D_th, less in between. The old marker -1
took -pi, fidelity cos^2(pi) = 1 to d = D_th: the same gate.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import torch

from qmacn_ros.env.config import load_env_config
from qmacn_ros.env.energy import battery_energy_j
from qmacn_ros.env.normalize import OUT_OF_RANGE, ObservationNormalizer
from qmacn_ros.quantum import gates
from qmacn_ros.quantum.circuit import reference_probabilities
from qmacn_ros.quantum.config import QNNConfig
from qmacn_ros.quantum.networks import QuantumActor
from qmacn_ros.schema import load_section

ROOT = Path(__file__).resolve().parents[1]
PROFILES = [ROOT / "config" / "default.yaml", ROOT / "config" / "paper.yaml"]


def _gate_fidelity(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """|tr(A^dag B) / 2|^2 of batched 2x2 unitaries: 1 iff equal up to a global phase."""
    tr = torch.einsum("...ji,...ji->...", a.conj(), b)
    return (tr.abs() / 2.0) ** 2


@pytest.mark.parametrize("profile", PROFILES, ids=lambda p: p.stem)
@pytest.mark.parametrize("encoding", ["rx", "ry", "rz"])
def test_marker_gate_is_far_from_every_in_range_distance(profile, encoding):
    scale = load_section(profile, "actor", QNNConfig).input_scale
    assert scale == pytest.approx(math.pi)
    enc = {"rx": gates.rx, "ry": gates.ry, "rz": gates.rz}[encoding]
    d = torch.linspace(0.0, 1.0, 1001, dtype=torch.float64)
    marker = enc(torch.full_like(d, scale * OUT_OF_RANGE))
    fid = _gate_fidelity(marker, enc(scale * d))
    np.testing.assert_allclose(fid.numpy(), np.cos(scale * (d.numpy() - OUT_OF_RANGE) / 2.0) ** 2, atol=1e-12)
    assert float(fid.max()) == pytest.approx(0.5, abs=1e-12)          # at d = 0 and d = D_th
    assert float(fid[0]) == pytest.approx(0.5) and float(fid[-1]) == pytest.approx(0.5)
    # the old marker -1: the very gate of d = D_th, up to a global phase
    old = _gate_fidelity(enc(torch.full_like(d, -scale)), enc(scale * d))
    assert float(old[-1]) == pytest.approx(1.0, abs=1e-12)


def _bhattacharyya_fidelity(p: torch.Tensor, q: torch.Tensor) -> torch.Tensor:
    """(sum sqrt(p q))^2 of measured distributions; an upper bound of the states' fidelity."""
    return (torch.sqrt(p * q).sum(-1)) ** 2


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_actor_states_differ_for_unseen_and_every_in_range_neighbour(seed):
    """The whole default actor circuit: unseen neighbour vs neighbour at each in-range distance."""
    env = load_env_config(PROFILES[0])
    cfg = load_section(PROFILES[0], "actor", QNNConfig)
    cfg_double = QNNConfig(**{**cfg.__dict__, "precision": "complex128"})
    torch.manual_seed(seed)
    actor = QuantumActor(cfg_double, 7, 5)
    d_th = env.world.observation_range_m
    norm = ObservationNormalizer(env)
    raw = np.array([1400.0, 1600.0, 0.0, 800.0, 300.0, -1.0, 0.95 * battery_energy_j(env.uav)])

    def probs(x: np.ndarray) -> torch.Tensor:
        xt = torch.as_tensor(x, dtype=torch.float64)
        angles = actor.ansatz.chunked_angles(xt, cfg.input_scale)
        return reference_probabilities(actor.ansatz, actor.weights.detach().double(), angles,
                                       torch.complex128)

    distances = np.linspace(0.0, d_th, 301)
    in_range = np.repeat(raw[None], distances.size, axis=0)
    in_range[:, 5] = distances
    x_in = norm(in_range).astype(np.float64)
    x_out = norm(raw[None]).astype(np.float64)
    assert x_out[0, 5] == OUT_OF_RANGE
    fid = _bhattacharyya_fidelity(probs(x_out), probs(x_in))
    assert float(fid.max()) < 0.95       # measured 0.79-0.88 for seeds 0-2; the old marker gives 1
    # the old marker collides: -1 gives the distribution of d = D_th exactly
    x_old = x_out.copy()
    x_old[0, 5] = -1.0
    assert float(_bhattacharyya_fidelity(probs(x_old), probs(x_in[-1:]))[0]) == pytest.approx(1.0, abs=1e-10)
