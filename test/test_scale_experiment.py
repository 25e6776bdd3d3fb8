"""Experiment 11 (#27 item 6): the qmacn_summary benchmark and the committed scale profiles and claims."""

from __future__ import annotations

from pathlib import Path

import yaml

from qmacn_ros.experiments.batching import plan_batches
from qmacn_ros.experiments.plan import experiment_plan
from qmacn_ros.experiments.prestated import load_claims
from qmacn_ros.experiments.trainer import batch_key, run_config
from qmacn_ros.interface.profile import load_config
from qmacn_ros.learning.algorithms import NetworkSizes, build_critic

ROOT = Path(__file__).resolve().parents[1]
FOLDER = ROOT / "docs/results/scale_5seeds"


def test_qmacn_summary_is_qmacn_with_the_summary_critic_input_and_the_same_seeds() -> None:
    project = load_config(FOLDER / "m8/profile.yaml")
    plan = experiment_plan(project)
    full = next(s for s in plan if s.name == "qmacn" and s.seed == 500)
    summary = next(s for s in plan if s.name == "qmacn_summary" and s.seed == 500)
    assert (summary.algo, summary.noise, summary.critic_input) == ("qmacn", "none", "uav_summary")
    assert full.critic_input is None and run_config(project, full).training.critic_input == "full"
    cfg = run_config(project, summary)
    assert cfg.training.critic_input == "uav_summary"
    assert cfg.env == run_config(project, full).env   # same world and episodes: paired by seed
    assert batch_key(project, full) != batch_key(project, summary)   # never one batch
    env = cfg.env
    critic = build_critic("qmacn", cfg.actor, cfg.critic, cfg.training,
                          NetworkSizes(8, env.obs_dim, env.state_dim), 500)
    assert critic.critic.input_dim == 8 * (1 + 3)   # M (1 + H) inputs, not 2 M N = 800


def test_profiles_and_claims_are_the_planned_experiment() -> None:
    used = set()
    for other in ROOT.glob("docs/results/**/profile.yaml"):
        if FOLDER not in other.parents:
            ex = yaml.safe_load(other.read_text())["experiment"]
            used |= set(range(ex["seed_base"], ex["seed_base"] + ex["seeds"]))
    for m, users in ((8, 50), (16, 100)):
        project = load_config(FOLDER / f"m{m}/profile.yaml")
        shipped = load_config(ROOT / f"config/scale{m}.yaml")
        world = project.env.world
        assert project.env == shipped.env and (world.n_uavs, world.n_users) == (m, users)
        ex = project.experiment
        assert (ex.episodes, ex.seeds, ex.seed_base) == (2500, 5, 500)
        assert not used & set(range(500, 505))     # fresh seeds
        plan = experiment_plan(project)
        assert sorted({s.name for s in plan}) == ["cmarl", "qmacn", "qmacn_summary", "random"]
        claims = load_claims(FOLDER / f"m{m}/claims.yaml")
        assert claims.decision == "t" and claims.margin_pct == 5.0
        assert {c.a for c in claims.claims} | {c.b for c in claims.claims} <= set(ex.benchmarks)
        # 5 seeds of each benchmark in --jobs 2: batches of 3 and 2, the largest fits the memory budget
        batches = plan_batches(project, plan, None, 2, memory_bytes=24 << 30)
        assert sorted(len(b) for b in batches) == [2, 2, 2, 2, 3, 3, 3, 3]
