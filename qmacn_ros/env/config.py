"""Typed, validated configuration of the mobile-access world (the ``env`` section of a profile).

Units are in the field names (``_m``, ``_s``, ``_w``, ``_dbm`` ...). The defaults are the
non-degenerate ``config/default.yaml`` profile (see ``docs/environment.md``); ``config/paper.yaml``
holds the paper's literal numbers.
"""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, get_args

from qmacn_ros.schema import ConfigError, bounded, build, load_section, replace

#: which noise a world has (section 4-C): none, GPS (state), wind (action) or both; the one definition
NoiseMode = Literal["none", "state", "action", "dual"]
NOISE_MODES: tuple[str, ...] = get_args(NoiseMode)
NoiseRegime = Literal["paper", "strong"]
NOISE_REGIMES: tuple[str, ...] = ("paper", "strong")

# Table MCS (appendix A): Rx sensitivity [dBm] and maximum data rate [Mbps], MCS0..MCS12 as printed.
MCS_SENSITIVITY_DBM = (-78.0, -68.0, -66.0, -65.0, -64.0, -63.0, -62.0, -61.0, -59.0, -55.0, -54.0, -53.0)
MCS_RATE_MBPS = (27.5, 385.0, 770.0, 962.5, 1155.0, 1540.0, 1925.0, 2310.0, 2502.5, 3080.0, 3850.0, 4620.0)

# Horns Rev 1 sector frequencies [%] for the 12 directions the wind blows FROM (0 = N, clockwise,
# 30 deg sectors), the site of the paper's wind data (Feng & Shen 2015, June 1999 - May 2002).
HORNS_REV_ROSE = (3.597152, 3.948682, 5.167395, 7.000154, 8.364547, 6.43485,
                  8.643194, 11.77051, 15.15757, 14.73792, 10.01205, 5.165975)


@dataclass(frozen=True)
class WorldConfig:
    """Map, fleet, users and time."""

    width_m: float = bounded(3000.0, gt=0.0, doc="map extent along x (east)")
    height_m: float = bounded(3000.0, gt=0.0, doc="map extent along y (north)")
    n_uavs: int = bounded(4, ge=1, le=64)
    n_users: int = bounded(25, ge=1, le=2000)
    altitude_m: float = bounded(100.0, gt=0.0, doc="fixed flight altitude above ground")
    episode_s: float = bounded(1800.0, gt=0.0, doc="episode length T (paper: 30 min)")
    step_s: float = bounded(10.0, gt=0.0, doc="duration of one decision step")
    observation_range_m: float = bounded(1500.0, gt=0.0, doc="D_th of the observation d_mm'")

    def __post_init__(self) -> None:
        steps = self.episode_s / self.step_s
        if abs(steps - round(steps)) > 1e-9 * steps or round(steps) < 1:
            raise ConfigError("step_s", f"episode_s / step_s must be a positive integer, got {steps:g}")


@dataclass(frozen=True)
class UavConfig:
    """Rotary-wing UAV (Table UAV, DJI Phantom 4 Pro v2) with the typos corrected (docs/environment.md)."""

    speed_mps: float = bounded(20.0, gt=0.0, doc="flight speed v")
    mass_kg: float = bounded(1.375, gt=0.0, doc="aircraft mass; weight W = mass * g in newtons")
    gravity_mps2: float = bounded(9.81, gt=0.0)
    rotor_radius_m: float = bounded(0.4, gt=0.0, doc="R")
    rotor_disc_area_m2: float = bounded(0.503, gt=0.0, doc="A (table: pi R^2 rounded to 0.503)")
    rotor_solidity: float = bounded(0.05, gt=0.0, le=1.0, doc="s")
    blade_angular_velocity_rad_s: float = bounded(300.0, gt=0.0, doc="Omega; U_tip = Omega R")
    air_density_kg_m3: float = bounded(1.225, gt=0.0, doc="rho")
    mean_induced_velocity_mps: float = bounded(4.03, gt=0.0, doc="v_0 in hover (table value)")
    fuselage_drag_ratio: float = bounded(0.6, ge=0.0, doc="d_0")
    profile_drag_coefficient: float = bounded(0.012, ge=0.0, doc="delta")
    induced_power_correction: float = bounded(0.1, ge=0.0, doc="k")
    battery_mah: float = bounded(5870.0, gt=0.0)
    battery_v: float = bounded(15.2, gt=0.0)
    service_ceiling_m: float = bounded(6000.0, gt=0.0)
    initial_charge: tuple[float, float] = bounded((0.9, 1.0), gt=0.0, le=1.0,
                                                  doc="range of the initial state of charge (uniform)")

    def __post_init__(self) -> None:
        lo, hi = self.initial_charge
        if lo > hi:
            raise ConfigError("initial_charge", f"lower bound {lo} exceeds upper bound {hi}")


@dataclass(frozen=True)
class ChannelConfig:
    """60 GHz IEEE 802.11ad link (appendix A)."""

    carrier_ghz: float = bounded(60.0, gt=0.0)
    path_loss_exponent: float = bounded(2.0, gt=0.0, doc="n in Eq. (Loss)")
    tx_power_dbm: float = bounded(24.0, le=60.0)
    max_gain_dbi: float = bounded(19.0, ge=0.0, le=60.0)
    beamwidth_az_deg: float = bounded(10.0, gt=0.0, le=360.0, doc="phi_3 (full half-power beamwidth)")
    beamwidth_el_deg: float = bounded(10.0, gt=0.0, le=180.0, doc="theta_3")
    rx_gain_dbi: float = bounded(3.0, ge=-20.0, le=60.0)
    bandwidth_hz: float = bounded(2.16e9, gt=0.0)
    noise_psd_dbm_hz: float = bounded(-174.0)
    noise_extra_db: float = bounded(15.0, ge=0.0, doc="implementation loss 10 dB + noise figure 5 dB")
    interference_rx_gain: bool = True
    mcs_sensitivity_dbm: tuple[float, ...] = MCS_SENSITIVITY_DBM
    mcs_rate_mbps: tuple[float, ...] = bounded(MCS_RATE_MBPS, gt=0.0)

    def __post_init__(self) -> None:
        sens, rates = self.mcs_sensitivity_dbm, self.mcs_rate_mbps
        if len(sens) == 0:
            raise ConfigError("mcs_sensitivity_dbm", "the MCS table must not be empty")
        if len(sens) != len(rates):
            raise ConfigError("mcs_rate_mbps", f"expected {len(sens)} rates (one per row), got {len(rates)}")
        if any(b <= a for a, b in itertools.pairwise(sens)):
            raise ConfigError("mcs_sensitivity_dbm", "sensitivities must increase strictly")
        if any(b <= a for a, b in itertools.pairwise(rates)):
            raise ConfigError("mcs_rate_mbps", "rates must increase strictly")


@dataclass(frozen=True)
class TrafficConfig:
    """Users' requested service (Eq. quality); rates kappa are in Mbps."""

    class_probabilities: tuple[float, float, float] = bounded((1 / 3, 1 / 3, 1 / 3), ge=0.0,
                                                              doc="video, online gaming, web")
    video_rate_mbps: tuple[float, float] = bounded((500.0, 2500.0), gt=0.0)
    gaming_rate_mbps: tuple[float, float] = bounded((50.0, 500.0), gt=0.0)
    web_rate_mbps: tuple[float, float] = bounded((10.0, 100.0), gt=0.0)
    w_a: float = bounded(0.01, gt=0.0)
    w_b: float = bounded(1024.0, ge=0.0)
    w_c: float = bounded(1.0, gt=0.0)
    w_d: float = bounded(1.0, ge=1.0, doc=">= 1 keeps log(w_c kappa + w_d) >= 0")

    def __post_init__(self) -> None:
        if sum(self.class_probabilities) <= 0.0:
            raise ConfigError("class_probabilities", "must not all be zero")
        for name in ("video_rate_mbps", "gaming_rate_mbps", "web_rate_mbps"):
            lo, hi = getattr(self, name)
            if lo > hi:
                raise ConfigError(name, f"lower bound {lo} exceeds upper bound {hi}")


@dataclass(frozen=True)
class StrongNoiseConfig:
    """The ``strong`` noise regime (issue 14): the same laws, GPS unit and wind coupling replaced."""

    gps_unit_m: float = bounded(30.0, gt=0.0, doc="metres per unit of z (30 m RMS per axis)")
    wind_coupling: float = bounded(1.0, ge=0.0, le=1.0, doc="share of the wind velocity that drifts the UAV")


@dataclass(frozen=True)
class NoiseConfig:
    """State noise (GPS, generalized Cauchy) and action noise (wind, Weibull + wind rose), section 4-C.

    ``regime`` "paper" uses the fields as they are; "strong" replaces ``gps_unit_m`` and
    ``wind_coupling`` by those of ``strong`` (:meth:`active` gives the parameters in force).
    ``state_model`` / ``action_model`` name entries of ``qmacn_ros.env.noise.NOISE_MODELS``.
    """

    state_noise: bool = False
    action_noise: bool = False
    regime: NoiseRegime = "paper"
    state_model: str = "generalized_cauchy"
    action_model: str = "weibull_rose"
    gps_k: float = bounded(0.2, gt=0.0, doc="impulsiveness k")
    gps_v: float = bounded(40.0, gt=0.0, doc="v")
    gps_sigma2: float = bounded(0.22, gt=0.0, doc="sigma_z^2 in gps_unit_m^2")
    gps_unit_m: float = bounded(5.0, gt=0.0, doc="metres per unit of z")
    wind_scale_mps: float = bounded(10.97, gt=0.0, doc="Weibull scale")
    wind_shape: float = bounded(2.29, gt=0.0, doc="Weibull shape")
    wind_rose: tuple[float, ...] = bounded(HORNS_REV_ROSE, ge=0.0,
                                           doc="weights of the directions the wind blows from, N clockwise")
    wind_coupling: float = bounded(0.1, ge=0.0, le=1.0, doc="share of the wind velocity that drifts the UAV")
    strong: StrongNoiseConfig = field(default_factory=StrongNoiseConfig)

    def __post_init__(self) -> None:
        if len(self.wind_rose) == 0 or sum(self.wind_rose) <= 0.0:
            raise ConfigError("wind_rose", "needs at least one sector with positive weight")
        from qmacn_ros.env.noise import noise_model

        for key, kind in (("state_model", "state"), ("action_model", "action")):
            try:
                noise_model(getattr(self, key), kind)
            except ValueError as exc:
                raise ConfigError(key, str(exc)) from None

    def active(self) -> NoiseConfig:
        """The parameters in force under ``regime`` (regime "paper": this config itself)."""
        if self.regime == "paper":
            return self
        return dataclasses.replace(self, gps_unit_m=self.strong.gps_unit_m,
                                   wind_coupling=self.strong.wind_coupling)


@dataclass(frozen=True)
class RewardConfig:
    """Eq. (reward)."""

    weight: float = bounded(0.01, gt=0.0, doc="w_c")
    overlap_form: Literal["one_minus_tau", "tau"] = "one_minus_tau"


@dataclass(frozen=True)
class NormalizeConfig:
    """The normalisation step between the env and the networks (``normalize.py``, docs/environment.md).

    ``state_order`` "user": the state as defined, s = [c_mn, q_mn] with users in their drawn order;
    "canonical": each UAV's row of c and of q sorted in descending order (its served users' qualities,
    best first, then zeros). Users are exchangeable (i.i.d., redrawn every episode) and served by at most
    one UAV (q_mn > 0 iff c_mn = 1), so this is the same state up to a relabelling of the users that
    cannot change its value; it frees the critic from learning that invariance.
    """

    state_order: Literal["user", "canonical"] = "canonical"   # config/paper.yaml: "user"


@dataclass(frozen=True)
class EnvConfig:
    """The ``env`` section of a profile."""

    world: WorldConfig = field(default_factory=WorldConfig)
    uav: UavConfig = field(default_factory=UavConfig)
    channel: ChannelConfig = field(default_factory=ChannelConfig)
    traffic: TrafficConfig = field(default_factory=TrafficConfig)
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    normalize: NormalizeConfig = field(default_factory=NormalizeConfig)

    def __post_init__(self) -> None:
        if self.world.altitude_m > self.uav.service_ceiling_m:
            raise ConfigError(
                "world.altitude_m",
                f"{self.world.altitude_m} m is above the service ceiling uav.service_ceiling_m "
                f"= {self.uav.service_ceiling_m} m",
            )
        if self.uav.speed_mps * self.world.step_s > max(self.world.width_m, self.world.height_m):
            raise ConfigError("world.step_s", "one move is longer than the map")

    @property
    def steps_per_episode(self) -> int:
        return round(self.world.episode_s / self.world.step_s)

    @property
    def obs_dim(self) -> int:
        """Length of one UAV's observation o_m = [x, y, d_m0..d_m(M-1), e_m]: 2 + M + 1."""
        return 2 + self.world.n_uavs + 1

    @property
    def state_dim(self) -> int:
        """Length of the global state s = {c_mn, q_mn}: 2 M N."""
        return 2 * self.world.n_uavs * self.world.n_users

    @property
    def noise_mode(self) -> NoiseMode:
        s, a = self.noise.state_noise, self.noise.action_noise
        return "dual" if s and a else "state" if s else "action" if a else "none"


def load_env_config(path: str | Path) -> EnvConfig:
    """Load and validate the ``env`` section of the profile at ``path``."""
    return load_section(path, "env", EnvConfig)


def build_env_config(data: dict) -> EnvConfig:
    """Validate a plain mapping (the ``env`` section) into an EnvConfig."""
    return build(EnvConfig, data, "env")


def with_scale(config: EnvConfig, n_uavs: int | None = None, n_users: int | None = None) -> EnvConfig:
    """A validated copy of ``config`` with ``n_uavs`` UAVs and ``n_users`` users (None keeps the profile's
    number; the map and everything else stay: the shipped scale profiles grow the map, docs/environment.md
    "Scale profiles"). The result is the profile written with these two numbers (same digest); a number
    out of the world's bounds is a ConfigError naming the field and its flag (--uavs, --users)."""
    world = config.world
    for field_name, flag, value in (("n_uavs", "--uavs", n_uavs), ("n_users", "--users", n_users)):
        if value is None:
            continue
        try:
            world = replace(world, "env.world", **{field_name: value})
        except ConfigError as exc:
            raise ConfigError(exc.key, f"{exc.message} ({flag})") from None
    return config if world == config.world else replace(config, "env", world=world)


def with_noise(config: EnvConfig, mode: NoiseMode, regime: NoiseRegime | None = None) -> EnvConfig:
    """A validated copy of ``config`` with the state/action noise switches set for ``mode`` and, if given,
    the noise ``regime`` ("paper" or "strong"; None keeps the profile's)."""
    if mode not in NOISE_MODES:
        raise ConfigError("env.noise", f"noise mode must be one of {', '.join(NOISE_MODES)}; got {mode!r}")
    if regime is not None and regime not in NOISE_REGIMES:
        raise ConfigError("env.noise.regime", f"must be one of {list(NOISE_REGIMES)}, got {regime!r}")
    changes = {"state_noise": mode in ("state", "dual"), "action_noise": mode in ("action", "dual")}
    if regime is not None:
        changes["regime"] = regime
    noise = replace(config.noise, "env.noise", **changes)
    return replace(config, "env", noise=noise)

