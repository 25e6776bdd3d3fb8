"""60 GHz IEEE 802.11ad channel (appendix A): path loss, ITU Gaussian antenna, noise, MCS, Shannon."""

from __future__ import annotations

import math

import numpy as np

from qmacn_ros.env.config import ChannelConfig


def path_loss_db(distance_m: np.ndarray | float, ch: ChannelConfig) -> np.ndarray:
    """L(d) = 32.5 + 20 log10(f_GHz) + 10 n log10(d) [dB], Eq. (Loss), d the 3D distance in metres."""
    return 32.5 + 20.0 * math.log10(ch.carrier_ghz) + 10.0 * ch.path_loss_exponent * np.log10(distance_m)


def gain_from_delta_db(delta: np.ndarray | float, ch: ChannelConfig) -> np.ndarray:
    """ITU Gaussian pattern, Eq. (radiation): Gmax - 12 D^2 for D < 1, Gmax - 12 - 15 ln D for D >= 1."""
    d = np.asarray(delta, dtype=float)
    far = ch.max_gain_dbi - 12.0 - 15.0 * np.log(np.maximum(d, 1.0))
    return np.where(d < 1.0, ch.max_gain_dbi - 12.0 * d**2, far)


def pattern_delta(offset_rad: np.ndarray, roll_rad: np.ndarray | float, ch: ChannelConfig) -> np.ndarray:
    """Delta = |Sigma_ddag * Sigma_dag|: the angular offset from boresight over the elliptical beamwidth.

    ``offset_rad`` is Sigma_ddag = arccos(cos phi cos theta); ``roll_rad`` is the direction of the offset
    around the boresight, atan(tan theta / sin phi). With equal beamwidths Delta = offset / phi_3.
    """
    phi3 = math.radians(ch.beamwidth_az_deg)
    theta3 = math.radians(ch.beamwidth_el_deg)
    inv_width = np.sqrt((np.cos(roll_rad) / phi3) ** 2 + (np.sin(roll_rad) / theta3) ** 2)
    return np.abs(offset_rad * inv_width)


def antenna_gain_db(phi_rad: np.ndarray | float, theta_rad: np.ndarray | float,
                    ch: ChannelConfig) -> np.ndarray:
    """G_dBi(phi, theta) for an azimuth offset ``phi`` and elevation offset ``theta`` from boresight."""
    phi = np.asarray(phi_rad, dtype=float)
    theta = np.asarray(theta_rad, dtype=float)
    offset = np.arccos(np.clip(np.cos(phi) * np.cos(theta), -1.0, 1.0))
    roll = np.arctan2(np.sin(theta), np.cos(theta) * np.sin(phi))
    return gain_from_delta_db(pattern_delta(offset, roll, ch), ch)


def noise_floor_dbm(ch: ChannelConfig) -> float:
    """n = kT + 10 log10(BW) + sigma [dBm] (sigma = implementation loss + noise figure)."""
    return ch.noise_psd_dbm_hz + 10.0 * math.log10(ch.bandwidth_hz) + ch.noise_extra_db


def eirp_dbm(ch: ChannelConfig) -> float:
    """Transmit power plus maximum antenna gain [dBm] (43 dBm in the paper)."""
    return ch.tx_power_dbm + ch.max_gain_dbi


def boresight_rx_dbm(distance_m: np.ndarray | float, ch: ChannelConfig) -> np.ndarray:
    """Received power with the beam on the user: EIRP - L(d) + G_Rx [dBm]."""
    return eirp_dbm(ch) - path_loss_db(distance_m, ch) + ch.rx_gain_dbi


def range_for_level_m(level_dbm: float, ch: ChannelConfig) -> float:
    """3D distance at which the boresight received power falls to ``level_dbm``."""
    margin = eirp_dbm(ch) + ch.rx_gain_dbi - 32.5 - 20.0 * math.log10(ch.carrier_ghz) - level_dbm
    return 10.0 ** (margin / (10.0 * ch.path_loss_exponent))


def mcs_index(level_dbm: np.ndarray | float, ch: ChannelConfig) -> np.ndarray:
    """Highest MCS whose sensitivity is <= ``level_dbm`` (a table row index), -1 below the first row."""
    sens = np.asarray(ch.mcs_sensitivity_dbm)
    return np.searchsorted(sens, np.asarray(level_dbm, dtype=float), side="right") - 1


def mcs_rate_mbps(level_dbm: np.ndarray | float, ch: ChannelConfig) -> np.ndarray:
    """Achievable 802.11ad data rate [Mbps] for a sensitivity-equivalent level (0 below MCS0)."""
    rates = np.concatenate([[0.0], np.asarray(ch.mcs_rate_mbps)])
    return rates[mcs_index(level_dbm, ch) + 1]


def shannon_mbps(sinr_linear: np.ndarray | float, ch: ChannelConfig) -> np.ndarray:
    """C = BW log2(1 + SINR) [Mbps], Eq. (Shannon)."""
    return ch.bandwidth_hz * np.log2(1.0 + np.asarray(sinr_linear, dtype=float)) / 1e6

