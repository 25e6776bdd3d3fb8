"""Energy, channel and QoS formulas against independently computed numbers (NOTES.md, the paper)."""

import math

import numpy as np
import pytest

from qmacn_ros.env.channel import (
    antenna_gain_db,
    boresight_rx_dbm,
    gain_from_delta_db,
    mcs_rate_mbps,
    noise_floor_dbm,
    path_loss_db,
    range_for_level_m,
    shannon_mbps,
)
from qmacn_ros.env.config import ChannelConfig, EnvConfig, TrafficConfig, UavConfig
from qmacn_ros.env.energy import (
    battery_energy_j,
    blade_profile_power,
    flight_power,
    hover_power,
    induced_power,
    travel_power,
)
from qmacn_ros.env.quality import GAMING, VIDEO, WEB, quality
from qmacn_ros.schema import replace

UAV = UavConfig()
CH = ChannelConfig()


def test_uav_power_matches_the_notes():
    # W = 1.375 kg * 9.81 N/kg; A = 0.503 m^2; U_tip = 300 * 0.4 = 120 m/s.
    assert blade_profile_power(UAV) == pytest.approx(0.012 / 8 * 1.225 * 0.05 * 0.503 * 120.0**3, rel=1e-12)
    assert blade_profile_power(UAV) == pytest.approx(79.86, abs=0.01)
    assert induced_power(UAV) == pytest.approx(49.09, abs=0.01)
    assert hover_power(UAV) == pytest.approx(128.95, abs=0.01)
    assert travel_power(UAV) == pytest.approx(170.3, abs=0.05)
    assert battery_energy_j(UAV) == pytest.approx(321.2e3, abs=0.1e3)
    assert battery_energy_j(UAV) / hover_power(UAV) / 60 == pytest.approx(41.5, abs=0.1)


def test_forward_flight_terms_by_hand():
    v, v0 = 20.0, 4.03
    blade = 79.86 * (1 + 3 * v**2 / 120.0**2)
    induced = 49.09 * math.sqrt(math.sqrt(1 + v**4 / (4 * v0**4)) - v**2 / (2 * v0**2))
    parasite = 0.5 * 0.6 * 1.225 * 0.05 * 0.503 * v**3
    assert travel_power(UAV) == pytest.approx(blade + induced + parasite, abs=0.02)
    assert float(flight_power(UAV, 0.0)) == pytest.approx(hover_power(UAV), rel=1e-12)


def test_noise_floor_path_loss_and_ranges():
    assert noise_floor_dbm(CH) == pytest.approx(-65.66, abs=0.005)
    assert float(path_loss_db(1.0, CH)) == pytest.approx(32.5 + 20 * math.log10(60), abs=1e-12)
    assert float(path_loss_db(1000.0, CH) - path_loss_db(100.0, CH)) == pytest.approx(20.0)
    assert range_for_level_m(-78.0, CH) == pytest.approx(626, abs=1.0)
    assert float(boresight_rx_dbm(range_for_level_m(-78.0, CH), CH)) == pytest.approx(-78.0)
    # NOTES: at 2500 m the nadir Rx is about -90 dBm.
    assert float(boresight_rx_dbm(2500.0, CH)) == pytest.approx(-90.0, abs=0.1)


def test_antenna_pattern_values_and_continuity():
    assert float(gain_from_delta_db(0.0, CH)) == 19.0
    assert float(gain_from_delta_db(0.5, CH)) == pytest.approx(16.0)      # half-power at half the beamwidth
    assert float(gain_from_delta_db(math.e, CH)) == pytest.approx(19 - 12 - 15)
    below, at, above = gain_from_delta_db(np.array([1 - 1e-9, 1.0, 1 + 1e-9]), CH)
    assert at == pytest.approx(7.0)
    assert below == pytest.approx(7.0, abs=1e-6) and above == pytest.approx(7.0, abs=1e-6)
    assert float(antenna_gain_db(math.radians(5), 0.0, CH)) == pytest.approx(16.0)
    assert float(antenna_gain_db(0.0, math.radians(5), CH)) == pytest.approx(16.0)


def test_elliptic_beam_uses_each_plane_width():
    ch = replace(CH, "env.channel", beamwidth_az_deg=10.0, beamwidth_el_deg=20.0)
    assert float(antenna_gain_db(math.radians(10), 0.0, ch)) == pytest.approx(7.0)    # Delta = 10/10
    assert float(antenna_gain_db(0.0, math.radians(10), ch)) == pytest.approx(16.0)   # Delta = 10/20


@pytest.mark.parametrize(("level", "rate"), [
    (-90.0, 0.0), (-78.0001, 0.0), (-78.0, 27.5), (-68.0001, 27.5), (-68.0, 385.0),
    (-62.063, 1540.0), (-53.0001, 3850.0), (-53.0, 4620.0), (-20.0, 4620.0),
])
def test_mcs_lookup_at_the_table_edges(level, rate):
    assert float(mcs_rate_mbps(level, CH)) == rate


def test_shannon():
    assert float(shannon_mbps(1.0, CH)) == pytest.approx(2160.0)
    assert float(shannon_mbps(0.0, CH)) == 0.0


def test_quality_function():
    tr = TrafficConfig()
    rate = np.array([1024.0, 0.0, 27.5, 100.0])
    cls = np.array([VIDEO, VIDEO, GAMING, WEB])
    q = quality(rate, cls, tr)
    assert q[0] == pytest.approx(0.5)
    assert q[1] == pytest.approx(1 / (1 + math.exp(0.01 * 1024)))
    assert q[2] == pytest.approx(math.log(28.5))
    assert q[3] == pytest.approx(math.log(101.0))


def test_default_profile_is_consistent():
    cfg = EnvConfig()
    assert cfg.steps_per_episode == 180
    assert cfg.world.altitude_m < range_for_level_m(-78.0, cfg.channel)
