"""Rotary-wing UAV propulsion power, Eqs. (hovering) and (round-trip traveling) (Zeng et al. 2019).

The paper's typos are corrected (docs/environment.md): W is a weight in newtons (mass * g),
U_tip = Omega * R (not Omega * R^2) and the blade-profile term is P_o (1 + 3 v^2 / U_tip^2).
"""

from __future__ import annotations

import math

import numpy as np

from qmacn_ros.env.config import UavConfig


def rotor_disc_area(uav: UavConfig) -> float:
    """A [m^2], the table's value of pi R^2 (0.503 for R = 0.4 m)."""
    return uav.rotor_disc_area_m2


def tip_speed(uav: UavConfig) -> float:
    """U_tip = Omega R [m/s]."""
    return uav.blade_angular_velocity_rad_s * uav.rotor_radius_m


def blade_profile_power(uav: UavConfig) -> float:
    """P_o = delta/8 rho s A Omega^3 R^3 [W], Eq. (hovering)."""
    return (uav.profile_drag_coefficient / 8.0 * uav.air_density_kg_m3 * uav.rotor_solidity
            * rotor_disc_area(uav) * tip_speed(uav) ** 3)


def induced_power(uav: UavConfig) -> float:
    """P_i = (1 + k) W^{3/2} / sqrt(2 rho A) [W], Eq. (hovering), W = m g in newtons."""
    weight_n = uav.mass_kg * uav.gravity_mps2
    return (1.0 + uav.induced_power_correction) * weight_n**1.5 / math.sqrt(
        2.0 * uav.air_density_kg_m3 * rotor_disc_area(uav))


def hover_power(uav: UavConfig) -> float:
    """mu_m while hovering: P_o + P_i [W], Eq. (hovering)."""
    return blade_profile_power(uav) + induced_power(uav)


def flight_power(uav: UavConfig, speed_mps: float | np.ndarray) -> float | np.ndarray:
    """mu_m in forward flight at ``speed_mps`` [W], Eq. (round-trip traveling); equals hover at v = 0."""
    v = np.asarray(speed_mps, dtype=float)
    v0 = uav.mean_induced_velocity_mps
    blade = blade_profile_power(uav) * (1.0 + 3.0 * v**2 / tip_speed(uav) ** 2)
    induced = induced_power(uav) * np.sqrt(np.sqrt(1.0 + v**4 / (4.0 * v0**4)) - v**2 / (2.0 * v0**2))
    parasite = 0.5 * uav.fuselage_drag_ratio * uav.air_density_kg_m3 * uav.rotor_solidity * (
        rotor_disc_area(uav) * v**3)
    out = blade + induced + parasite
    return float(out) if out.ndim == 0 else out


def travel_power(uav: UavConfig) -> float:
    """Forward-flight power at the configured flight speed [W]."""
    return float(flight_power(uav, uav.speed_mps))


def battery_energy_j(uav: UavConfig) -> float:
    """Battery capacity [J] = mAh * 3.6 * V."""
    return uav.battery_mah * 3.6 * uav.battery_v


def action_power_table(uav: UavConfig, n_actions: int = 5) -> np.ndarray:
    """Power drawn by each action index [W]: 0 hover, 1..4 moves at the flight speed."""
    table = np.full(n_actions, travel_power(uav))
    table[0] = hover_power(uav)
    return table
