"""qmacn-hardware (experiments/hardware_*.py): config, policies, the paired evaluation, the cost counts."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from qmacn_ros.experiments import hardware_cli, hardware_cost, hardware_eval
from qmacn_ros.experiments.hardware_config import HardwareConfig, HardwareCostConfig, HardwareEvalConfig
from qmacn_ros.experiments.hardware_policies import load_fleet
from qmacn_ros.experiments.rollout import evaluate
from qmacn_ros.quantum import QNNConfig, QuantumActor
from qmacn_ros.quantum.devices import EngineBackend
from qmacn_ros.schema import ConfigError, build, load_yaml
from qmacn_ros.seeding import EVAL_ACTION, EVAL_EPISODE, derive_seed

SHIPPED = "policies/qmacn_default.pt"


def test_the_committed_study_config_is_valid_and_bad_values_name_their_key():
    config = build(HardwareConfig, load_yaml("config/hardware.yaml"), "")
    assert len(config.eval.devices) >= 2 and config.eval.shots >= 1
    for bad, key in (({"devices": ["fake_nowhere"]}, r"eval\.devices\[0\]"),
                     ({"readout_error": [0.7]}, r"eval\.readout_error"),
                     ({"episodes": 0}, r"eval\.episodes"), ({"policies": []}, r"eval\.policies"),
                     ({"shots": 0}, r"eval\.shots")):
        with pytest.raises(ConfigError, match=key):
            build(HardwareEvalConfig, bad, "eval")
    with pytest.raises(ConfigError, match=r"cost\.devices\[1\]"):
        build(HardwareCostConfig, {"devices": ["fake_fez", "x"]}, "cost")


def test_load_fleet_reads_the_shipped_policy_and_refuses_what_is_not_one(tmp_path):
    fleet = load_fleet(SHIPPED)
    assert fleet.seed == 202 and len(fleet.actors) == 4
    assert not fleet.env.noise.state_noise and not fleet.env.noise.action_noise
    with pytest.raises(ConfigError, match="no such policy"):
        load_fleet(str(tmp_path / "missing"))
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(ConfigError, match="not a loadable torch file"):
        load_fleet(str(tmp_path / "junk.pt"))
    data = torch.load(SHIPPED, weights_only=True)
    data["source"] = {}
    torch.save(data, tmp_path / "final.pt")
    with pytest.raises(ConfigError, match="names no run seed"):
        load_fleet(str(tmp_path))  # a run folder whose final.pt says nothing of its seed
    checkpoint = {**data, "format": 1, "critic": {}, "progress": {"seed": 7}}   # what a run leaves
    torch.save(checkpoint, tmp_path / "final.pt")
    assert load_fleet(str(tmp_path)).seed == 7


@pytest.mark.slow  # trains and evaluates a small fleet: ~20 s
def test_the_exact_backend_replays_the_offline_evaluation_and_losses_are_paired():
    fleet = load_fleet(SHIPPED)
    config = HardwareEvalConfig(episodes=2, batch=2, devices=())
    exact = hardware_eval.evaluate_fleet(fleet, EngineBackend("exact"), config)
    seeds = [derive_seed(fleet.seed, EVAL_EPISODE, i) for i in range(2)]
    offline = evaluate(fleet.env, list(fleet.actors), seeds, derive_seed(fleet.seed, EVAL_ACTION, 1), 2)
    np.testing.assert_allclose(exact.episodes["mean_support_rate"], offline.episodes["mean_support_rate"])
    noisy = hardware_eval.evaluate_fleet(fleet, EngineBackend("p", {"readout_error": 0.2}), config)
    table = hardware_eval.policy_table([exact, noisy])
    assert table[0]["mean_support_rate_loss"]["mean"] == 0.0
    diff = np.subtract(exact.episodes["mean_support_rate"], noisy.episodes["mean_support_rate"]).mean()
    assert table[1]["mean_support_rate_loss"]["mean"] == pytest.approx(diff)
    assert noisy.episodes["mean_support_rate"] != exact.episodes["mean_support_rate"]
    across = hardware_eval.across_policies([table, table])
    assert across[1]["mean_support_rate_loss"]["mean"] == pytest.approx(diff)
    assert across[1]["mean_support_rate_loss"]["ci95"] == pytest.approx(0.0)


def test_a_native_kernel_actor_gets_engine_noise_like_an_auto_one():
    """Experiment 12's checkpoints say kernel: native, which simulates no noise: the noisy twin runs on
    the kernel auto picks (torch for noise) with the same weights."""
    actors = {}
    for kernel in ("native", "auto"):
        torch.manual_seed(3)
        actors[kernel] = QuantumActor(QNNConfig(qubits=4, layers=2, kernel=kernel), 7, 5)
    x = np.random.default_rng(0).uniform(-1, 1, (3, 7))
    noisy = {k: EngineBackend("p", {"depolarizing": 0.01}).expectations(a, x) for k, a in actors.items()}
    np.testing.assert_allclose(noisy["native"], noisy["auto"], atol=1e-6)
    exact = EngineBackend("exact").expectations(actors["native"], x)
    assert np.abs(noisy["native"]).sum() < np.abs(exact).sum()   # depolarizing contracts <O> towards 0


def test_eval_cli_writes_json_table_and_figure(tmp_path):
    out = tmp_path / "hw"
    code = hardware_cli.main(["eval", "--episodes", "1", "--out", str(out), "--backend", "exact",
                              "--backend", "readout r=0.03"])
    assert code == 0
    result = json.loads((out / "eval.json").read_text())
    assert set(result["policies"][0]["episodes"]) == {"exact", "readout r=0.03"}
    assert "| readout r=0.03 |" in (out / "eval.md").read_text()
    assert (out / "eval.png").stat().st_size > 1000
    assert hardware_cli.main(["eval", "--out", str(out), "--backend", "readout"]) == 2  # no exact
    assert hardware_cli.main(["eval", "--out", str(out), "--policy", str(tmp_path / "none.pt")]) == 2


def test_eval_resume_writes_one_file_per_policy_and_does_not_run_it_again(tmp_path, monkeypatch):
    out = tmp_path / "hw"
    args = ["eval", "--episodes", "1", "--out", str(out), "--backend", "exact", "--backend", "readout r=0.03",
            "--resume"]
    assert hardware_cli.main(args) == 0
    part = out / "policies" / "seed202.json"
    first = json.loads((out / "eval.json").read_text())
    assert json.loads(part.read_text())["policy"] == first["policies"][0]

    def no_run(*_args):
        raise AssertionError("a finished policy was evaluated again")

    monkeypatch.setattr(hardware_cli, "evaluate_policy", no_run)
    (out / "eval.json").unlink()
    assert hardware_cli.main(args) == 0   # rebuilt from the part alone
    assert json.loads((out / "eval.json").read_text()) == first
    assert hardware_cli.main([*args[:2], "2", *args[3:]]) == 2   # 2 episodes: another study's file
    assert hardware_cli.main([*args, "--policy", SHIPPED, "--policy", SHIPPED]) == 2   # one seed twice


def test_cost_counts_follow_the_parameter_shift_rules_of_the_default_profile():
    shape, nets = hardware_cost.executions(HardwareCostConfig(), "config/default.yaml")
    # actor: 6 blocks x (4 U3 x 3 angles x 2 + 4 CU3 x (2 + 2 + 4)) = 336; critic: 50 blocks x 56 = 2800
    assert (shape["actor_shifted_circuits"], shape["critic_shifted_circuits"]) == (336, 2800)
    assert shape["per_decision"] == {"actor": 1} and shape["per_fleet_step"] == {"actor": 4}
    assert shape["per_update_round"] == {"critic": 4 * (2 * 32 + 32 * 2800), "actor": 4 * (32 + 32 * 336)}
    assert nets["critic"].num_parameters() == 1200


def test_the_16_uav_profile_costs_what_its_larger_inputs_imply():
    """Derived from the shapes alone: 4 qubits read 4 inputs per block; a block has 24 angles (4 U3 + 4
    CU3) and 56 shifted circuits. M = 16, N = 100: observation 2 + M + 1 = 19 -> 5 blocks x 3 layers; state
    2 M N = 3200 -> 800 blocks x 1 layer, 16 x the default's 2 x 4 x 25 = 200 (50 blocks)."""
    config = HardwareCostConfig(profiles=("config/default.yaml", "config/scale16.yaml"))
    base, _ = hardware_cost.executions(config, "config/default.yaml")
    big, nets = hardware_cost.executions(config, "config/scale16.yaml")
    assert (big["actor_parameters"], big["actor_shifted_circuits"]) == (15 * 24, 15 * 56)
    assert (big["critic_parameters"], big["critic_shifted_circuits"]) == (800 * 24, 800 * 56)
    assert big["critic_parameters"] == 16 * base["critic_parameters"]   # the state grows with M x N
    assert nets["critic"].input_dim == 16 * 200 and nets["actor"].input_dim == 19
    assert big["per_fleet_step"] == {"actor": 16}
    # per_agent: M mini-batches, each 2|B| values and |B| x K_c shifted critics, |B| (1 + K_a) actor runs
    assert big["per_update_round"] == {"critic": 16 * 32 * (2 + 800 * 56), "actor": 16 * 32 * (1 + 15 * 56)}
    ratio = big["per_update_round"]["critic"] / base["per_update_round"]["critic"]
    assert ratio == pytest.approx(4 * (2 + 44800) / (2 + 2800))   # ~64: 4 x the batches, 16 x the shifts
    with pytest.raises(ConfigError, match=r"cost\.profiles"):
        build(HardwareCostConfig, {"profiles": []}, "cost")


def test_cost_markdown_has_a_row_per_profile_device_and_unit():
    circuit = {"processor": "Eagle r3", "two_qubit_gate": "ecr", "qubits_used": 4, "depth": 9,
               "two_qubit_gates": 3, "two_qubit_depth": 3, "one_qubit_pulses": 5, "virtual_rz": 2,
               "duration_s": 1e-5, "readout_s": 1e-6, "rep_delay_s": 2.5e-4}
    totals = {"executions": 1, "shots": 8, "two_qubit_gates_per_shot_sum": 3, "circuit_time_s": 1e-4,
              "device_time_s": 2e-3}
    profiles = []
    for path, m in (("config/default.yaml", 4), ("config/scale16.yaml", 16)):
        shape, _ = hardware_cost.executions(HardwareCostConfig(), path)
        assert shape["n_uavs"] == m
        device = {"device": "fake_sherbrooke", "circuits": {"actor": circuit, "critic": circuit},
                  "totals": {u: totals for u in ("per_decision", "per_fleet_step", "per_update_round")}}
        profiles.append({"counts": shape, "devices": [device]})
    text = hardware_cost.markdown({"config": {"shots": 8, "optimization_level": 3, "seed": 0},
                                   "profiles": profiles})
    for label in ("default (M = 4)", "scale16 (M = 16)"):
        assert sum(line.startswith(f"| {label} | fake_sherbrooke") for line in text.splitlines()) == 2 + 3
    assert "critic 22,938,624" in text   # 16 x 32 x (2 + 44,800), written out for the 16-UAV profile


def test_write_section_replaces_only_the_generated_block(tmp_path):
    doc = tmp_path / "q.md"
    doc.write_text(f"head\n{hardware_cost.BEGIN}\nold\n{hardware_cost.END}\ntail\n")
    hardware_cost.write_section(doc, "new table")
    assert doc.read_text() == f"head\n{hardware_cost.BEGIN}\nnew table\n{hardware_cost.END}\ntail\n"
    doc.write_text("no markers")
    with pytest.raises(ValueError, match="markers"):
        hardware_cost.write_section(doc, "x")


def test_the_shot_study_config_gives_exact_and_one_backend_per_shot_count():
    config = build(HardwareConfig, load_yaml("config/shots.yaml"), "").eval
    names = [b.name for b in hardware_eval.backends(config)]
    assert names == ["exact", "shots S=16", "shots S=64", "shots S=256", "shots S=1024", "shots S=8192"]
    with pytest.raises(ConfigError, match=r"eval\.shots_sweep"):
        build(HardwareConfig, {"eval": {"shots_sweep": [0]}}, "")


def test_the_20_seed_device_study_config_gives_the_stated_backends():
    config = build(HardwareConfig, load_yaml("config/hardware_20seeds.yaml"), "").eval
    names = [b.name for b in hardware_eval.backends(config)]
    assert names == ["exact", "shots S=1024", "depolarizing p=0.003", "depolarizing p=0.01", "readout r=0.03",
                     "fake_sherbrooke", "fake_fez"]
    assert config.episodes == config.batch and config.idle_noise
