"""Classical MLPs (CMARL) and checkpoints (weights_only, atomic, exact resume)."""

import numpy as np
import pytest
import torch

from qmacn_ros.learning import (
    ClassicalActor,
    ClassicalCritic,
    CTDELearner,
    ReplayBuffer,
    TrainingConfig,
    checkpoint_dict,
    load_checkpoint,
    matched_hidden,
    mlp_parameter_count,
    save_checkpoint,
)
from qmacn_ros.schema import build


def test_mlp_parameter_count_and_matching():
    assert mlp_parameter_count(7, 5, 3, 1) == 7 * 3 + 3 + 3 * 5 + 5
    assert ClassicalActor(7, 5, 3).num_parameters() == 44
    critic = ClassicalCritic(200, 4, layers=2)
    assert critic.num_parameters() == mlp_parameter_count(200, 1, 4, 2) == 804 + 20 + 5
    assert matched_hidden(7, 5, 44) == 3
    assert matched_hidden(7, 5, 50) == 3  # 44 is closer than 57
    assert matched_hidden(7, 5, 52) == 4  # 57 is closer than 44
    assert matched_hidden(200, 1, 36) == 1  # nothing smaller than one hidden unit (203 parameters)


def test_flat_parameters_round_trip_and_architecture():
    a, b = ClassicalActor(7, 5, 8), ClassicalActor(7, 5, 8)
    b.set_flat_parameters(a.get_flat_parameters())
    x = torch.rand(4, 7)
    assert torch.equal(a(x), b(x)) and a(x).shape == (4, 5)
    assert a.architecture() == "mlp-actor:hidden=8,layers=1,in=7,out=5"
    with pytest.raises(ValueError, match="expected"):
        b.set_flat_parameters(torch.zeros(3))
    assert ClassicalCritic(9, 4)(torch.rand(6, 9)).shape == (6,)


def make(seed=0):
    torch.manual_seed(seed)
    cfg = build(TrainingConfig, {"learning_starts": 8, "batch_size": 8, "target_network": True}, "training")
    learner = CTDELearner([ClassicalActor(3, 5, 4) for _ in range(2)], ClassicalCritic(4, 4), cfg)
    buf = ReplayBuffer(100, 4, 2, 3, seed=seed)
    rng = np.random.default_rng(seed)
    n = 40
    buf.add(rng.random((n, 4)), rng.random((n, 2, 3)), rng.integers(0, 5, (n, 2)), rng.random(n),
            rng.random((n, 4)), rng.random((n, 2, 3)), rng.random(n) < 0.1)
    return learner, buf


def test_checkpoint_round_trip_resumes_exactly(tmp_path):
    learner, buf = make()
    for _ in range(3):
        learner.update_from(buf)
    path = save_checkpoint(tmp_path / "run" / "ckpt.pt",
                           checkpoint_dict("cmarl", learner, {"training": {"gamma": 0.98}}, {"episode": 3},
                                           rng={"seed": 1}, buffer=buf))
    assert [p.name for p in path.parent.iterdir()] == ["ckpt.pt"]  # no temporary file left
    raw = torch.load(path, weights_only=True)
    assert raw["format"] == 1 and raw["algo"] == "cmarl" and len(raw["actors"]) == 2
    assert raw["architecture"]["actors"][0].startswith("mlp-actor")
    expected = [learner.update_from(buf) for _ in range(3)]

    other, other_buf = make(seed=5)
    data = load_checkpoint(path)
    other.load_state_dict(data)
    other_buf.load_state_dict(data["buffer"])
    assert other.updates == 3
    got = [other.update_from(other_buf) for _ in range(3)]
    assert got == expected
    for a, b in zip(learner.actors, other.actors, strict=True):
        assert torch.equal(a.get_flat_parameters(), b.get_flat_parameters())


def test_bad_checkpoints_are_rejected(tmp_path):
    with pytest.raises(ValueError, match="not found"):
        load_checkpoint(tmp_path / "missing.pt")
    broken = tmp_path / "broken.pt"
    broken.write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="not a loadable checkpoint"):
        load_checkpoint(broken)
    foreign = tmp_path / "foreign.pt"
    torch.save({"weights": torch.zeros(2)}, foreign)
    with pytest.raises(ValueError, match="format"):
        load_checkpoint(foreign)
