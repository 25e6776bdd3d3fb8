"""Scale as an input (#27 item 1): --uavs/--users over any profile give the written profile's digest, the
shipped scale profiles grow the default's map and users with the fleet, and qmacn-env-info says whether
a world is trivial or hopeless at its scale."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

from qmacn_ros.env.config import EnvConfig, with_scale
from qmacn_ros.env.info import scale_warnings
from qmacn_ros.experiments import experiment_cli, train_cli
from qmacn_ros.experiments.env_info_cli import main as env_info
from qmacn_ros.interface.profile import env_digest, load_config
from qmacn_ros.interface.scale import load_scaled, scaled, write_profile
from qmacn_ros.schema import ConfigError, to_dict

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ROOT / "config" / "default.yaml"
#: (profile, UAVs, users, map side in m): area and users in proportion to M from the default's 4 / 25 / 3 km
SCALES = [("scale8", 8, 50, 4243.0), ("scale16", 16, 100, 6000.0), ("scale32", 32, 200, 8485.0)]


def _written(tmp_path: Path, n_uavs: int, n_users: int) -> Path:
    """default.yaml with the two counts edited in its text: the profile a user would write by hand."""
    text = DEFAULT.read_text()
    assert text.count("    n_uavs: 4\n") == 1 and text.count("    n_users: 25\n") == 2
    text = text.replace("    n_uavs: 4\n", f"    n_uavs: {n_uavs}\n")
    text = text.replace("    n_users: 25\n", f"    n_users: {n_users}\n", 1)  # the world's, not quick's
    path = tmp_path / f"written_{n_uavs}_{n_users}.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(("n_uavs", "n_users"), [(16, 100), (8, 25), (4, 400), (64, 2000)])
def test_override_is_the_written_profile(tmp_path, n_uavs, n_users):
    project = load_scaled(DEFAULT, n_uavs, n_users)
    written = load_config(_written(tmp_path, n_uavs, n_users))
    assert project == written
    assert env_digest(project.env) == env_digest(written.env) != env_digest(EnvConfig())
    assert (project.env.world.n_uavs, project.env.world.n_users) == (n_uavs, n_users)
    assert project.env.state_dim == 2 * n_uavs * n_users and project.env.obs_dim == 3 + n_uavs


def test_no_override_keeps_the_default_profile_and_its_digest(tmp_path):
    project = load_config(DEFAULT)
    assert scaled(project) is project and scaled(project, 4, 25) == project
    assert env_digest(load_scaled(DEFAULT).env) == env_digest(EnvConfig())
    back = load_config(write_profile(load_scaled(DEFAULT, 12, 75), tmp_path / "p.yaml"))
    assert back == load_scaled(DEFAULT, 12, 75)  # every section survives the fleet's written profile


@pytest.mark.parametrize(("n_uavs", "n_users", "key", "flag"), [
    (65, None, "env.world.n_uavs", "--uavs"), (0, None, "env.world.n_uavs", "--uavs"),
    (None, 2001, "env.world.n_users", "--users"), (4, 0, "env.world.n_users", "--users")])
def test_out_of_bounds_counts_name_field_and_flag(n_uavs, n_users, key, flag):
    with pytest.raises(ConfigError) as info:
        with_scale(EnvConfig(), n_uavs, n_users)
    assert info.value.key == key and flag in str(info.value)


@pytest.mark.parametrize(("name", "n_uavs", "n_users", "side"), SCALES)
def test_scale_profiles_are_the_default_grown_with_the_fleet(name, n_uavs, n_users, side):
    project, default = load_config(ROOT / "config" / f"{name}.yaml"), load_config(DEFAULT)
    w, d = project.env.world, default.env.world
    assert (w.n_uavs, w.n_users, w.width_m, w.height_m) == (n_uavs, n_users, side, side)
    assert w.n_users / w.n_uavs == d.n_users / d.n_uavs == 6.25  # users per UAV
    assert w.width_m == pytest.approx(d.width_m * math.sqrt(n_uavs / d.n_uavs), abs=1.0)  # area in proportion
    assert project.experiment.quick.n_users == n_users
    ours, theirs = to_dict(project), to_dict(default)
    for section in (ours, theirs):  # what the scale changes; everything else must be the default's
        for key in ("width_m", "height_m", "n_uavs", "n_users"):
            section["env"]["world"].pop(key)
        section["experiment"]["quick"].pop("n_users")
    assert ours == theirs


def test_clis_take_the_scale_and_refuse_bad_counts(capsys):
    args = experiment_cli.parser().parse_args(["--config", str(DEFAULT), "--out", "x", "--quick",
                                               "--uavs", "8", "--users", "40"])
    project = experiment_cli.resolve(args)
    assert (project.env.world.n_uavs, project.env.world.n_users) == (8, 40)  # the flags win over quick
    assert project.env.world.episode_s == load_config(DEFAULT).experiment.quick.episode_s
    args = experiment_cli.parser().parse_args(["--config", str(DEFAULT), "--out", "x", "--quick",
                                               "--uavs", "8"])
    assert experiment_cli.resolve(args).env.world.n_users == 25  # quick's users where --users is not given
    assert train_cli.main(["--config", str(DEFAULT), "--algo", "random", "--out", "x", "--uavs", "65"]) == 2
    assert "env.world.n_uavs: must be <= 64, got 65 (--uavs)" in capsys.readouterr().err
    assert env_info(["--config", str(DEFAULT), "--users", "3000"]) == 2
    assert "(--users)" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        train_cli.parser().parse_args(["--config", "c", "--algo", "qmacn", "--out", "x", "--uavs", "-1"])


def test_scale_warnings_tell_trivial_and_hopeless_worlds():
    fine = {"tiling_support_rate": 0.53, "random_walk_support_rate": 0.36, "kmeans_support_rate": 0.74}
    assert scale_warnings(fine) == []
    assert scale_warnings({**fine, "tiling_support_rate": 0.998})[0].startswith("trivial: ")
    assert scale_warnings({**fine, "random_walk_support_rate": 0.95})[0].startswith("trivial: ")
    hopeless = {"tiling_support_rate": 0.05, "random_walk_support_rate": 0.03, "kmeans_support_rate": 0.12}
    assert scale_warnings(hopeless)[0].startswith("hopeless: ")
    assert scale_warnings({**hopeless, "kmeans_support_rate": 0.0}) == []  # "degenerate" says it already


@pytest.mark.slow
def test_env_info_finds_16_uavs_on_the_default_map_trivial_and_scale16_not(capsys):
    assert env_info(["--config", str(DEFAULT), "--config", str(ROOT / "config" / "scale16.yaml"),
                     "--uavs", "16", "--users", "100", "--seeds", "2", "--json"]) == 0
    reports = yaml.safe_load(capsys.readouterr().out)
    small, scaled16 = reports[str(DEFAULT)], reports[str(ROOT / "config" / "scale16.yaml")]
    assert small["n_uavs"] == scaled16["n_uavs"] == 16 and small["users_per_km2"] == pytest.approx(100 / 9)
    assert small["tiling_support_rate"] > 0.9 and any(w.startswith("trivial") for w in small["warnings"])
    assert not any(w.startswith(("trivial", "hopeless")) for w in scaled16["warnings"])
    walk, tiling = scaled16["random_walk_support_rate"], scaled16["tiling_support_rate"]
    assert walk < tiling < scaled16["kmeans_support_rate"]
