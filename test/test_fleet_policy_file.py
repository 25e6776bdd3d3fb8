"""The fleet's given policy (#14 item 9): policy files, their export, their checks (no rclpy here)."""

from __future__ import annotations

import importlib.util
import json

import numpy as np
import pytest
import torch
from fleet_profile import N_UAVS, ROOT, write_small_profile

from qmacn_ros.env.mobile_access import N_ACTIONS
from qmacn_ros.fleet import packing
from qmacn_ros.interface import parameters, policy_file
from qmacn_ros.interface.profile import config_dict, env_digest, load_config
from qmacn_ros.learning.algorithms import NetworkSizes, build_networks
from qmacn_ros.learning.checkpoint import checkpoint_dict, save_checkpoint
from qmacn_ros.learning.ctde import CTDELearner
from qmacn_ros.schema import ConfigError
from qmacn_ros.tools import policy_check

DEFAULT_PROFILE = ROOT / "config" / "default.yaml"


def fleet_networks(profile, seed: int, algo: str = "qmacn") -> tuple[list, torch.nn.Module]:
    """The networks the learner node builds for ``algo`` (learning.algorithms, the profile's sizes)."""
    p = load_config(profile)
    sizes = NetworkSizes(p.env.world.n_uavs, p.env.obs_dim, p.env.state_dim, N_ACTIONS)
    return build_networks(algo, p.actor, p.critic, p.training, sizes, seed)


def fleet_actors(profile, seed: int, algo: str = "qmacn") -> list:
    return fleet_networks(profile, seed, algo)[0]


def write_run(profile, run_dir, seed: int = 7, algo: str = "qmacn"):
    """A run folder whose final.pt is a checkpoint of networks built with ``seed`` (what a run leaves)."""
    actors, critic = fleet_networks(profile, seed, algo)
    training = load_config(profile).training.resolved(load_config(profile).env, 10.0)
    learner = CTDELearner(actors, critic, training)
    progress = {"episodes_done": 4, "episodes": 4, "name": algo, "noise": "none", "seed": seed}
    body = checkpoint_dict(algo, learner, config_dict(load_config(profile)), progress, rng={})
    run_dir.mkdir(parents=True)
    (run_dir / "summary.json").write_text(json.dumps({"name": "qmacn", "seed": seed, "episodes": 4}))
    return save_checkpoint(run_dir / "final.pt", body), actors


def flat(actors) -> list[np.ndarray]:
    return [a.get_flat_parameters().detach().numpy().copy() for a in actors]


@pytest.fixture
def small(tmp_path):
    return write_small_profile(tmp_path / "small.yaml")


def test_export_keeps_the_actors_and_where_they_came_from(tmp_path, small):
    final, trained = write_run(small, tmp_path / "runs" / "qmacn" / "seed7")
    out = tmp_path / "policy.pt"
    body = policy_file.export_policy(final, out, commit="abc123", note="test")
    assert out.stat().st_size < 20_000  # actors only (the checkpoint has the critic and optimizers too)
    assert out.stat().st_size < final.stat().st_size
    data = torch.load(out, weights_only=True)
    assert data["format"] == policy_file.FORMAT and data["policy_format"] == 1 and data["algo"] == "qmacn"
    assert set(data) == {"format", "policy_format", "algo", "actors", "architecture", "config", "source"}
    src = data["source"]
    assert src["run_dir"] == str((tmp_path / "runs" / "qmacn" / "seed7").resolve())
    assert src["seed"] == 7 and src["episodes_done"] == 4
    assert src["commit"] == "abc123" and src["note"] == "test"
    assert src["checkpoint_sha256"] == policy_file.file_sha256(final)
    assert src["profile_digest"] == policy_file.config_digest(config_dict(load_config(small)))
    assert src["env_digest"] == policy_file.env_digest(config_dict(load_config(small)))
    assert src["env_digest"] == env_digest(load_config(small).env)  # the one env digest the nodes send
    assert body["architecture"]["actors"] == [a.architecture() for a in trained]
    with pytest.raises(ValueError, match="is a policy file already"):
        policy_file.export_policy(out, tmp_path / "again.pt")


@pytest.mark.parametrize("kind", ["policy", "checkpoint"])
def test_load_into_gives_the_files_parameters(tmp_path, small, kind):
    final, trained = write_run(small, tmp_path / "run")
    path = final if kind == "checkpoint" else tmp_path / "policy.pt"
    if kind == "policy":
        policy_file.export_policy(final, path)
    actors = fleet_actors(small, seed=0)  # the fleet's own seed: other initial parameters
    assert not all(np.array_equal(a, b) for a, b in zip(flat(actors), flat(trained), strict=True))
    info = policy_file.load_into(path, actors, small)
    assert info.kind == kind and info.algo == "qmacn" and info.source["seed"] == 7 and not info.warnings
    for m, (a, b) in enumerate(zip(flat(actors), flat(trained), strict=True)):
        np.testing.assert_array_equal(a, b)
        # what goes out as v1 carries the file's checksum
        assert packing.pack(actors[m], m, 1).checksum == parameters.checksum(b)
    x = torch.rand(2, 2 + N_UAVS + 1)
    torch.testing.assert_close(actors[1](x), trained[1](x))
    assert "seed 7" in info.describe()


def test_a_profile_with_another_world_is_a_warning(tmp_path, small):
    final, _ = write_run(small, tmp_path / "run")
    other = tmp_path / "other.yaml"
    other.write_text(small.read_text().replace("observation_range_m: 1500.0", "observation_range_m: 1400.0"))
    assert other.read_text() != small.read_text()
    info = policy_file.load_into(final, fleet_actors(other, 0), other)
    assert info.warnings and "another env section" in info.warnings[0]


def test_bad_files_are_config_errors_naming_the_parameter_and_the_file(tmp_path, small):
    actors = fleet_actors(small, 0)
    before = flat(actors)
    final, _ = write_run(small, tmp_path / "run")
    policy = tmp_path / "policy.pt"
    policy_file.export_policy(final, policy)

    def fails(path, match, nets=actors):
        with pytest.raises(ConfigError, match=match) as err:
            policy_file.load_into(path, nets)
        assert err.value.key == "learner.policy_file" and str(path) in str(err.value)

    fails(tmp_path / "missing.pt", "policy file not found")
    (tmp_path / "corrupt.pt").write_bytes(b"not a torch file at all")
    fails(tmp_path / "corrupt.pt", "not a loadable torch file")
    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes(policy.read_bytes()[:200])
    fails(truncated, "not a loadable torch file")
    torch.save({"weights": torch.zeros(3)}, tmp_path / "foreign.pt")
    fails(tmp_path / "foreign.pt", "neither a qmacn_ros policy file nor a qmacn_ros checkpoint")
    data = torch.load(policy, weights_only=True)
    torch.save({**data, "policy_format": 99}, tmp_path / "future.pt")
    fails(tmp_path / "future.pt", "policy file format 99")
    torch.save({**data, "actors": []}, tmp_path / "empty.pt")
    fails(tmp_path / "empty.pt", "holds no actors")
    torch.save({**data, "actors": data["actors"][:2],
                "architecture": {"actors": data["architecture"]["actors"][:2]}}, tmp_path / "two.pt")
    fails(tmp_path / "two.pt", f"holds 2 actors, the fleet has {N_UAVS} UAVs")
    bad = [dict(a) for a in data["actors"]]
    bad[2] = {k: torch.full_like(v, float("nan")) for k, v in bad[2].items()}
    torch.save({**data, "actors": bad}, tmp_path / "nan.pt")
    fails(tmp_path / "nan.pt", "actor 2 has non-finite parameters")
    # a policy of the small profile's 3-qubit actors cannot fly the default profile's 4-qubit ones
    default_actors = fleet_actors(DEFAULT_PROFILE, 0)
    fails(policy, "actor 0 is 'quantum-actor:qubits=3.*the fleet's profile builds 'quantum-actor:qubits=4",
          nets=default_actors[:N_UAVS])
    fails(policy, f"holds {N_UAVS} actors, the fleet has 4 UAVs", nets=default_actors)
    # an architecture string that lies about the tensors
    arch = torch.load(policy, weights_only=True)
    arch["actors"][0] = {k: v[:1] for k, v in arch["actors"][0].items()}
    torch.save(arch, tmp_path / "shapes.pt")
    fails(tmp_path / "shapes.pt", "actor 0's tensors")
    for a, b in zip(flat(actors), before, strict=True):  # nothing was loaded by any of the failures
        np.testing.assert_array_equal(a, b)


def test_resolve_trained_untrained_default_and_file(tmp_path, monkeypatch):
    monkeypatch.setattr(policy_file, "shipped_policy", lambda algo="qmacn": None)
    assert policy_file.resolve("untrained", 0)[0] is None
    with pytest.raises(ValueError, match="no shipped qmacn policy"):
        policy_file.resolve("trained", 0)
    path, sentence = policy_file.resolve("default", 0)
    assert path is None and "no shipped qmacn policy" in sentence
    shipped = tmp_path / "qmacn_default.pt"
    shipped.write_bytes(b"x")
    monkeypatch.setattr(policy_file, "shipped_policy",
                        lambda algo="qmacn": shipped if algo == "qmacn" else None)
    assert policy_file.resolve("trained", 5)[0] == shipped
    assert policy_file.resolve("default", 0) == (shipped, f"trained: the shipped policy {shipped} "
                                                          "(the default with --training 0)")
    assert policy_file.resolve("default", 3)[0] is None  # training runs start from the seed's networks
    assert policy_file.resolve(str(shipped), 0)[0] == shipped.resolve()
    assert policy_file.resolve(str(tmp_path / "nope.pt"), 0)[0] == tmp_path / "nope.pt"
    # a CMARL fleet has no shipped policy: trained is an error, the default the seed's networks
    with pytest.raises(ValueError, match=r"no shipped cmarl policy .*cmarl_default\.pt"):
        policy_file.resolve("trained", 0, "cmarl")
    assert policy_file.resolve("default", 0, "cmarl")[0] is None


def test_a_policy_of_another_algorithm_is_refused(tmp_path, small, capsys):
    """#10 item 2: a QMACN file never flies a CMARL fleet, nor a CMARL file a QMACN fleet."""
    q_final, _ = write_run(small, tmp_path / "q")
    c_final, c_trained = write_run(small, tmp_path / "c", algo="cmarl")
    cmarl = fleet_actors(small, 0, "cmarl")
    for path, actors, algo, other in ((q_final, cmarl, "cmarl", "qmacn"),
                                      (c_final, fleet_actors(small, 0), "qmacn", "cmarl")):
        with pytest.raises(ConfigError, match=f"is a '{other}' policy, the fleet flies '{algo}' "
                                              f"\\(fleet.sh --algo {other} flies it\\)") as err:
            policy_file.load_into(path, actors, small, algo=algo)
        assert err.value.key == "learner.policy_file" and str(path) in str(err.value)
        code, out, err_text = run_check(capsys, str(path), "--profile", str(small), "--algo", algo)
        assert code == 2 and f"is a '{other}' policy" in err_text
    info = policy_file.load_into(c_final, cmarl, small, algo="cmarl")  # its own algorithm flies
    assert info.algo == "cmarl"
    for a, b in zip(flat(cmarl), flat(c_trained), strict=True):
        np.testing.assert_array_equal(a, b)
    code, out, _ = run_check(capsys, str(c_final), "--profile", str(small), "--algo", "cmarl")
    assert code == 0 and out.strip() == str(c_final.resolve())


def test_shipped_policy_is_installed_where_setup_py_puts_it():
    """setup.py installs policies/*.pt to share/qmacn_ros/policies; fleet.sh's trained is that file."""
    text = (ROOT / "setup.py").read_text()
    assert 'f"share/{PACKAGE}/policies", sorted(glob("policies/*.pt"))' in text
    assert policy_file.SOURCE_POLICY == ROOT / "policies" / "qmacn_default.pt"
    found = policy_file.shipped_policy()
    assert found is None or found.name == "qmacn_default.pt"
    if policy_file.SOURCE_POLICY.is_file():  # a shipped policy flies the default profile
        info = policy_file.load_into(policy_file.SOURCE_POLICY, fleet_actors(DEFAULT_PROFILE, 0),
                                     DEFAULT_PROFILE)
        assert info.kind == "policy" and info.algo == "qmacn"
        assert info.source.get("run_dir") and info.source.get("seed") is not None


def run_check(capsys, *args) -> tuple[int, str, str]:
    """``python -m qmacn_ros.tools.policy_check check ARGS`` (in process: the CLI is its main)."""
    code = policy_check.main(["check", *args])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_check_command_prints_the_file_or_exits_2_naming_it(tmp_path, small, capsys):
    final, _ = write_run(small, tmp_path / "run")
    record = tmp_path / "policy.json"
    code, out, err = run_check(capsys, str(final), "--profile", str(small), "--write", str(record))
    assert code == 0, err
    assert out.strip() == str(final.resolve()) and "checkpoint" in err
    written = json.loads(record.read_text())
    assert written["file"] == str(final.resolve()) and written["sha256"] == policy_file.file_sha256(final)
    code, out, err = run_check(capsys, "untrained", "--profile", str(small))
    assert code == 0 and out.strip() == "" and "untrained" in err
    code, out, err = run_check(capsys, str(tmp_path / "missing.pt"), "--profile", str(small))
    assert code == 2 and f"policy file not found: {tmp_path / 'missing.pt'}" in err
    code, out, err = run_check(capsys, str(final), "--profile", str(DEFAULT_PROFILE))
    assert code == 2 and "learner.policy_file" in err and str(final) in err


def export_script():
    spec = importlib.util.spec_from_file_location("export_policy", ROOT / "scripts" / "export_policy.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_export_script(tmp_path, small, capsys):
    final, trained = write_run(small, tmp_path / "run")
    out = tmp_path / "shipped.pt"
    assert export_script().main([str(final), str(out), "--commit", "deadbeef"]) == 0
    assert json.loads(capsys.readouterr().out)["source"]["commit"] == "deadbeef"
    actors = fleet_actors(small, 0)
    policy_file.load_into(out, actors)
    for a, b in zip(flat(actors), flat(trained), strict=True):
        np.testing.assert_array_equal(a, b)
    assert export_script().main([str(tmp_path / "no.pt"), str(out)]) == 2
    assert str(tmp_path / "no.pt") in capsys.readouterr().err
