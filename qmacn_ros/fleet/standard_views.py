"""The figures of the sim's standard-message views (docs/fleet.md "Standard topics"), without rclpy.

From one :class:`~qmacn_ros.fleet.sim_effects.Views` effect (batch row 0 of the env's ``StepInfo``):

* each UAV's true pose (map frame, ENU metres, z the altitude) and its velocity over the step that led
  here (the displacement of the move and the wind drift, / ``step_s``; zero at an episode's step 0 and when
  the previous step's views were not seen),
* its GPS fix in WGS-84 (:mod:`qmacn_ros.interface.geodesy`, the profile's ``geodetic_origin``): the
  env's GPS-reported position ``gps_xy`` = true position + the injected state noise n_s (x and y; the
  altitude carries none), and the per-axis variance of that noise,
* its battery: charge and capacity [Ah] at the battery's voltage (the env models energy, not voltage),
  the fraction of energy left, and the mean current drawn over the step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from qmacn_ros.env.config import EnvConfig, NoiseConfig
from qmacn_ros.env.energy import battery_energy_j
from qmacn_ros.env.noise import noise_model
from qmacn_ros.fleet.sim_effects import Views
from qmacn_ros.interface.geodesy import GeodeticOrigin, enu_to_geodetic


def gps_variance_m2(noise: NoiseConfig) -> float | None:
    """Per-axis variance [m^2] of the GPS error the env injects under ``noise`` (its regime's parameters):
    0 without state noise; the state model's RMS squared; None where the law has no finite variance."""
    active = noise.active()
    if not active.state_noise:
        return 0.0
    rms = noise_model(active.state_model, "state").summary(active).get("gps_noise_rms_m")
    return None if rms is None or not math.isfinite(rms) else float(rms) ** 2


@dataclass(frozen=True)
class UavFigures:
    """One step's figures of every UAV (first axis: the UAV)."""

    position_m: np.ndarray  # (M, 3) true, map frame
    velocity_mps: np.ndarray  # (M, 3) over the step that led here, map frame
    battery_fraction: np.ndarray  # (M,) energy left / capacity, in [0, 1]
    charge_ah: np.ndarray  # (M,)
    current_a: np.ndarray  # (M,) mean over the step, negative: discharging
    alive: np.ndarray  # (M,) bool


class StandardViews:
    """Builds :class:`UavFigures` from the sim's views; :meth:`seen` every step keeps the velocities."""

    def __init__(self, env: EnvConfig, origin: GeodeticOrigin) -> None:
        self.origin = origin
        self.step_s = env.world.step_s
        self.voltage_v = env.uav.battery_v
        self.capacity_ah = env.uav.battery_mah / 1000.0
        self.capacity_j = battery_energy_j(env.uav)
        self.gps_variance_m2 = gps_variance_m2(env.noise)
        self._last: tuple[int, int, np.ndarray] | None = None

    def seen(self, views: Views) -> None:
        """Remember the step's true positions (cheap: a reference to the env's fresh array)."""
        self._last = (views.episode, views.step, views.out.info.uav_xy[0])

    def uavs(self, views: Views) -> UavFigures:
        """The figures of ``views`` (call before :meth:`seen` of the same views)."""
        i = views.out.info
        xy, alt = np.asarray(i.uav_xy[0], dtype=float), np.asarray(i.altitude_m[0], dtype=float)
        velocity = np.zeros((len(xy), 3))
        if self._last is not None and self._last[:2] == (views.episode, views.step - 1):
            velocity[:, :2] = (xy - self._last[2]) / self.step_s
        fraction = np.clip(np.asarray(i.energy_j[0], dtype=float) / self.capacity_j, 0.0, 1.0)
        power_w = np.asarray(i.energy_used_j[0], dtype=float) / self.step_s
        return UavFigures(np.column_stack([xy, alt]), velocity, fraction, fraction * self.capacity_ah,
                          -power_w / self.voltage_v, np.asarray(i.alive[0], dtype=bool))

    def fixes(self, views: Views) -> np.ndarray:
        """(M, 3): every UAV's GPS fix, latitude [deg], longitude [deg], ellipsoidal height [m]: the env's
        GPS-reported position (true + injected state noise) at the flight altitude, from ``origin``."""
        i = views.out.info
        gps = np.asarray(i.gps_xy[0], dtype=float)
        return np.stack(enu_to_geodetic(gps[:, 0], gps[:, 1], i.altitude_m[0], self.origin), axis=-1)
