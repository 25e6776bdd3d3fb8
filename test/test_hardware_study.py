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


def test_cost_counts_follow_the_parameter_shift_rules_of_the_default_profile():
    shape, nets = hardware_cost.executions(HardwareCostConfig())
    # actor: 6 blocks x (4 U3 x 3 angles x 2 + 4 CU3 x (2 + 2 + 4)) = 336; critic: 50 blocks x 56 = 2800
    assert (shape["actor_shifted_circuits"], shape["critic_shifted_circuits"]) == (336, 2800)
    assert shape["per_decision"] == {"actor": 1} and shape["per_fleet_step"] == {"actor": 4}
    assert shape["per_update_round"] == {"critic": 4 * (2 * 32 + 32 * 2800), "actor": 4 * (32 + 32 * 336)}
    assert nets["critic"].num_parameters() == 1200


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
