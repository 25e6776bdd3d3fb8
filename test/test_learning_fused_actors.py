"""The round's quantum actors stepped as one stack (BatchedLearner's fused actor step) train exactly as
one UAV at a time in Algorithm 1's order: same losses, same weights, same metrics.csv, bit for bit."""

import dataclasses
import filecmp
import functools

import pytest
import torch
from test_experiment_trainer import small_project

from qmacn_ros.experiments import trainer
from qmacn_ros.experiments.runs import RunSpec
from qmacn_ros.learning import batched
from qmacn_ros.learning.batched import BatchedLearner
from qmacn_ros.learning.ctde import CTDELearner
from qmacn_ros.learning.replay import Batch
from qmacn_ros.quantum import QNNConfig, QuantumActor, QuantumCritic
from qmacn_ros.quantum.stacked import QuantumStack

M, OBS, STATE, N = 3, 2 + 3 + 1, 24, 32


def _learners(tc, runs: int, actor_cfg: QNNConfig) -> list[CTDELearner]:
    torch.manual_seed(11)
    critic_cfg = dataclasses.replace(actor_cfg, layers=1, input_scale=0.1, shots=0)
    return [CTDELearner([QuantumActor(actor_cfg, OBS, 5) for _ in range(M)], QuantumCritic(critic_cfg, STATE),
                        tc) for _ in range(runs)]


def _batches(runs: int, count: int, rounds: int) -> list[list[Batch]]:
    g = torch.Generator().manual_seed(5)

    def one() -> Batch:
        return Batch(state=torch.rand(runs, N, STATE, generator=g),
                     observations=torch.rand(runs, N, M, OBS, generator=g),
                     actions=torch.randint(0, 5, (runs, N, M), generator=g),
                     reward=torch.rand(runs, N, generator=g),
                     next_state=torch.rand(runs, N, STATE, generator=g),
                     next_observations=torch.rand(runs, N, M, OBS, generator=g),
                     terminal=torch.rand(runs, N, generator=g) < 0.1)

    return [[one() for _ in range(count)] for _ in range(rounds)]


def _config(scheme: str = "per_agent"):
    return dataclasses.replace(small_project().training, update_scheme=scheme, reward_scale=1.0)


def _train(scheme: str, fuse: bool, actor_cfg: QNNConfig, runs: int = 2) -> tuple[list, list[CTDELearner]]:
    learners = _learners(_config(scheme), runs, actor_cfg)
    learner = BatchedLearner(learners, fuse_actors=fuse)
    torch.manual_seed(3)  # the shot draws (shots > 0) come from torch's global RNG
    losses = [learner.update(b) for b in _batches(runs, learner.batches_per_update, 3)]
    return losses, learners


def _same_networks(a: list[CTDELearner], b: list[CTDELearner]) -> None:
    for la, lb in zip(a, b, strict=True):
        for net_a, net_b in zip([*la.actors, la.critic], [*lb.actors, lb.critic], strict=True):
            assert torch.equal(net_a.weights, net_b.weights)
        for oa, ob in zip(la.actor_optimizers, lb.actor_optimizers, strict=True):
            sa, sb = oa.state_dict()["state"][0], ob.state_dict()["state"][0]
            assert torch.equal(sa["exp_avg_sq"], sb["exp_avg_sq"])


@pytest.mark.parametrize("scheme", ["per_agent", "joint"])
def test_fused_actor_step_equals_the_per_agent_order_bit_for_bit(scheme, monkeypatch):
    cfg = QNNConfig(qubits=4, layers=2)
    calls = []
    original = BatchedLearner._fused_actor_step
    monkeypatch.setattr(BatchedLearner, "_fused_actor_step",
                        lambda self, pending: calls.append(len(pending)) or original(self, pending))
    fused_losses, fused = _train(scheme, True, cfg)
    assert calls == [M] * 3  # every round's M actors in one step
    calls.clear()
    plain_losses, plain = _train(scheme, False, cfg)
    assert calls == []
    assert fused_losses == plain_losses
    _same_networks(fused, plain)
    assert fused[0].actors[0].weights.grad is not None  # the actors did train


def test_actors_with_shots_step_one_uav_at_a_time():
    """Shot sampling draws from torch's RNG: those actors keep Algorithm 1's order (not fused)."""
    cfg = QNNConfig(qubits=4, layers=1, shots=64)
    learner = BatchedLearner(_learners(_config(), 1, cfg))
    assert isinstance(learner.all_actors, QuantumStack) and not learner.all_actors.batched
    a, _ = _train("per_agent", True, cfg, runs=1)
    b, _ = _train("per_agent", False, cfg, runs=1)
    assert a == b


@pytest.mark.slow  # four short trainings
@pytest.mark.parametrize("algo", ["qmacn", "cmarl"])
def test_short_training_metrics_do_not_depend_on_fusing_the_actors(tmp_path, algo, monkeypatch):
    """Two runs batched (R = 2), fused vs the per-agent order: metrics.csv byte-identical."""
    project = small_project()
    specs = [RunSpec(algo, algo, "dual", seed, 5) for seed in (3, 4)]
    steps = []
    monkeypatch.setattr(batched.BatchedLearner, "_fused_actor_step",
                        functools.partialmethod(_counting, steps, batched.BatchedLearner._fused_actor_step))
    fused = trainer.train_batch(project, specs, [tmp_path / "f3", tmp_path / "f4"], evaluate_after=False)
    assert (len(steps) > 0) == (algo == "qmacn")
    monkeypatch.setattr(trainer, "BatchedLearner", functools.partial(BatchedLearner, fuse_actors=False))
    plain = trainer.train_batch(project, specs, [tmp_path / "p3", tmp_path / "p4"], evaluate_after=False)
    for f, p in zip(fused, plain, strict=True):
        assert f.completed and p.completed
        assert filecmp.cmp(f.directory / "metrics.csv", p.directory / "metrics.csv", shallow=False)
        a = torch.load(f.directory / "final.pt", weights_only=True)
        b = torch.load(p.directory / "final.pt", weights_only=True)
        for sa, sb in zip([*a["actors"], a["critic"]], [*b["actors"], b["critic"]], strict=True):
            assert all(torch.equal(sa[k], sb[k]) for k in sa)


def _counting(self, steps: list, step, pending):
    steps.append(len(pending))
    return step(self, pending)
