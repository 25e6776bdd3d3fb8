"""The generic config machinery rejects bad values and names the offending key."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import pytest

from qmacn_ros.schema import ConfigError, bounded, build, load_section, replace, to_dict


@dataclass(frozen=True)
class Antenna:
    max_gain_dbi: float = bounded(19.0, ge=0.0)
    beamwidth_deg: float = bounded(10.0, gt=0.0, le=180.0)


@dataclass(frozen=True)
class World:
    n_uavs: int = bounded(4, ge=1)
    altitude_m: float = bounded(100.0, gt=0.0)
    ceiling_m: float = bounded(6000.0, gt=0.0)
    antenna: Antenna = Antenna()
    mode: Literal["train", "infer"] = "train"
    rose: tuple[float, ...] = (0.5, 0.5)
    label: str | None = None

    def __post_init__(self) -> None:
        if self.altitude_m > self.ceiling_m:
            raise ConfigError(
                "altitude_m", f"{self.altitude_m} m is above the service ceiling {self.ceiling_m} m"
            )


def _error(data) -> ConfigError:
    with pytest.raises(ConfigError) as info:
        build(World, data, "env")
    return info.value


def test_defaults_and_valid_values_build():
    data = {"n_uavs": 2, "antenna": {"beamwidth_deg": 12}, "rose": [1, 0], "mode": "infer"}
    world = build(World, data, "env")
    assert world.n_uavs == 2 and world.antenna.beamwidth_deg == 12.0
    assert isinstance(world.antenna.beamwidth_deg, float)
    assert world.rose == (1.0, 0.0) and world.mode == "infer" and world.label is None


@pytest.mark.parametrize(
    ("data", "key", "fragment"),
    [
        ({"n_uav": 3}, "env.n_uav", "unknown key"),
        ({"n_uavs": "4"}, "env.n_uavs", "integer"),
        ({"n_uavs": True}, "env.n_uavs", "integer"),
        ({"n_uavs": 2.0}, "env.n_uavs", "integer"),
        ({"altitude_m": float("nan")}, "env.altitude_m", "finite"),
        ({"altitude_m": -5}, "env.altitude_m", "> 0.0"),
        ({"antenna": {"beamwidth_deg": 0}}, "env.antenna.beamwidth_deg", "> 0.0"),
        ({"antenna": {"max_gain_dbi": False}}, "env.antenna.max_gain_dbi", "number"),
        ({"antenna": 3}, "env.antenna", "mapping"),
        ({"mode": "fly"}, "env.mode", "one of"),
        ({"rose": [0.5, "x"]}, "env.rose[1]", "number"),
        ({"altitude_m": 7000}, "env.altitude_m", "service ceiling"),
        ({"label": 5}, "env.label", "string"),
    ],
)
def test_bad_values_are_rejected_naming_the_key(data, key, fragment):
    err = _error(data)
    assert err.key == key
    assert fragment in str(err)
    assert str(err).startswith(key)


def test_load_section_and_round_trip(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text("env:\n  n_uavs: 3\n  antenna: {max_gain_dbi: 20}\nother: {}\n")
    world = load_section(path, "env", World)
    assert world.n_uavs == 3 and world.antenna.max_gain_dbi == 20.0
    assert build(World, to_dict(world)) == world
    assert replace(world, n_uavs=5).n_uavs == 5
    with pytest.raises(ConfigError, match="n_uavs"):
        replace(world, "env", n_uavs=0)


def test_file_errors_are_config_errors(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_section(tmp_path / "missing.yaml", "env", World)
    bad = tmp_path / "bad.yaml"
    bad.write_text("env: [1, 2\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_section(bad, "env", World)
    scalar = tmp_path / "scalar.yaml"
    scalar.write_text("42\n")
    with pytest.raises(ConfigError, match="mapping"):
        load_section(scalar, "env", World)
