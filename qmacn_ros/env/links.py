"""Association, interference and rates for a batch of fleets (appendix A, section 5-A States).

One vectorised function over a leading batch dimension B, shared by the environment, the static
placement evaluator and the ROS simulator (through the environment).

Rules (docs/environment.md):
* A link UAV m -> user n *closes* if the UAV is alive and its boresight received power
  EIRP - L(d) + G_Rx reaches the MCS0 sensitivity. tau is the share of users with >= 2 closing links.
* Each user is associated with the closing UAV of highest boresight received power (best SNR).
* A UAV serves its users in turn (TDMA), steering its beam onto each. Interference at user n from
  another transmitting UAV m' is the expected power over m''s beam positions (uniform share of its
  users), through the ITU pattern at the angular offset between m''s beam and the direction to n.
* The sensitivity-equivalent level SINR_dB + noise floor picks the MCS (Table MCS); a user whose
  level falls below MCS0 under interference is not served (c_mn = 0).
* kappa = min(MCS rate, requested rate) [Mbps]; q_mn = quality(kappa) for served pairs, else 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from qmacn_ros.env.channel import noise_floor_dbm
from qmacn_ros.env.config import EnvConfig
from qmacn_ros.env.qos import quality


@dataclass(frozen=True)
class LinkResult:
    """Per-batch link outcome (shapes with B leading)."""

    serving_uav: np.ndarray     # (B, N) int, -1 none
    served: np.ndarray          # (B, M, N) bool, c_mn
    qos_mn: np.ndarray          # (B, M, N) float, q_mn (0 where not served)
    rate_mbps: np.ndarray       # (B, N) MCS rate delivered (min with request), 0 unserved
    shannon_mbps: np.ndarray    # (B, N) Shannon capacity of the associated link, 0 unassociated
    sinr_db: np.ndarray         # (B, N) SINR of the associated link, -inf unassociated
    qos: np.ndarray             # (B, N) q of each user (0 unserved)
    overlap: np.ndarray         # (B,) tau
    n_candidates: np.ndarray    # (B, N) number of closing links


class LinkModel:
    """Pre-computed constants of the link equations for one configuration."""

    def __init__(self, config: EnvConfig) -> None:
        ch = config.channel
        self.config = config
        self.pl0_db = 32.5 + 20.0 * math.log10(ch.carrier_ghz)          # Eq. (Loss) at d = 1 m
        self.exp10 = 10.0 * ch.path_loss_exponent
        self.signal_db = ch.tx_power_dbm + ch.max_gain_dbi + ch.rx_gain_dbi  # EIRP + G_Rx
        self.interf_rx_db = ch.rx_gain_dbi if ch.interference_rx_gain else 0.0
        self.noise_dbm = noise_floor_dbm(ch)
        self.noise_mw = 10.0 ** (self.noise_dbm / 10.0)
        self.sens = np.asarray(ch.mcs_sensitivity_dbm, dtype=float)
        self.rates = np.concatenate([[0.0], np.asarray(ch.mcs_rate_mbps, dtype=float)])
        self.gmax = ch.max_gain_dbi
        self.phi3 = math.radians(ch.beamwidth_az_deg)
        self.theta3 = math.radians(ch.beamwidth_el_deg)
        self.elliptic = ch.beamwidth_az_deg != ch.beamwidth_el_deg
        self.bw_hz = ch.bandwidth_hz

    def evaluate(self, uav_xyz: np.ndarray, user_xyz: np.ndarray, alive: np.ndarray,
                 requested_mbps: np.ndarray, traffic_class: np.ndarray) -> LinkResult:
        """Links for fleets ``uav_xyz`` (B, M, 3), users ``user_xyz`` (B, N, 3), ``alive`` (B, M)."""
        M = uav_xyz.shape[1]
        N = user_xyz.shape[1]
        diff = user_xyz[:, None, :, :] - uav_xyz[:, :, None, :]                   # (B, M, N, 3)
        dist = np.sqrt(np.einsum("bmnk,bmnk->bmn", diff, diff))
        dist = np.maximum(dist, 1e-3)
        unit = diff / dist[..., None]
        loss_db = self.pl0_db + self.exp10 * np.log10(dist)                        # Eq. (Loss)
        rx_dbm = self.signal_db - loss_db                                          # boresight Rx
        closes = (rx_dbm >= self.sens[0]) & alive[:, :, None]
        n_cand = closes.sum(axis=1)
        overlap = (n_cand >= 2).mean(axis=1)                                       # tau
        masked = np.where(closes, rx_dbm, -np.inf)
        best = masked.argmax(axis=1)                                               # (B, N)
        associated = n_cand > 0
        serving = np.where(associated, best, -1)

        # Beam n' of UAV s(n') points at user n'; its gain toward every user n.
        s_idx = np.where(associated, best, 0)
        unit_s = np.take_along_axis(unit, s_idx[:, :, None, None], axis=1)         # (B, N', N, 3)
        ar = np.arange(N)
        boresight = unit_s[:, ar, ar, :]                                           # (B, N', 3)
        cos_off = np.einsum("bpnk,bpk->bpn", unit_s, boresight)
        offset = np.arccos(np.clip(cos_off, -1.0, 1.0))                            # Sigma_ddag
        delta = offset * self._inverse_width(unit_s, boresight) if self.elliptic else offset / self.phi3
        gain_db = np.where(delta < 1.0, self.gmax - 12.0 * delta**2,               # Eq. (radiation)
                           self.gmax - 12.0 - 15.0 * np.log(np.maximum(delta, 1.0)))
        loss_s = np.take_along_axis(loss_db, s_idx[:, :, None], axis=1)            # (B, N', N)
        # Share of airtime of beam n' within its UAV: 1 / |S_m'|.
        onehot = (s_idx[:, :, None] == np.arange(M)) & associated[:, :, None]      # (B, N, M)
        counts = onehot.sum(axis=1).astype(float)                                  # |S_m|
        share = np.where(associated, 1.0 / np.maximum(np.take_along_axis(counts, s_idx, axis=1), 1.0), 0.0)
        other_uav = s_idx[:, :, None] != s_idx[:, None, :]                         # beam n' not from n's UAV
        interf_mw = 10.0 ** ((self.config.channel.tx_power_dbm + gain_db - loss_s + self.interf_rx_db) / 10.0)
        interf_mw = np.einsum("bp,bpn->bn", share, interf_mw * other_uav)           # Eq. (interference)

        sig_dbm = np.take_along_axis(rx_dbm, s_idx[:, None, :], axis=1)[:, 0, :]   # (B, N)
        sinr = 10.0 ** (sig_dbm / 10.0) / (self.noise_mw + interf_mw)
        sinr_db = 10.0 * np.log10(sinr)
        level = sinr_db + self.noise_dbm                                           # sensitivity-equivalent
        mcs = np.searchsorted(self.sens, level, side="right")
        mcs_rate = np.where(associated, self.rates[mcs], 0.0)
        served_user = mcs_rate > 0.0
        rate = np.where(served_user, np.minimum(mcs_rate, requested_mbps), 0.0)
        q_user = np.where(served_user, quality(rate, traffic_class, self.config.traffic), 0.0)
        served = (serving[:, None, :] == np.arange(M)[None, :, None]) & served_user[:, None, :]
        qos_mn = np.where(served, q_user[:, None, :], 0.0)
        shannon = np.where(associated, self.bw_hz * np.log2(1.0 + sinr) / 1e6, 0.0)   # Eq. (Shannon)
        return LinkResult(
            serving_uav=np.where(served_user, serving, -1), served=served, qos_mn=qos_mn, rate_mbps=rate,
            shannon_mbps=shannon, sinr_db=np.where(associated, sinr_db, -np.inf), qos=q_user,
            overlap=overlap, n_candidates=n_cand,
        )

    def _inverse_width(self, unit_s: np.ndarray, boresight: np.ndarray) -> np.ndarray:
        """Sigma_dag = sqrt((cos psi / phi_3)^2 + (sin psi / theta_3)^2), psi the roll of the offset."""
        up = np.array([0.0, 0.0, 1.0])
        h = np.cross(up, boresight)                                                # horizontal, _|_ beam
        norm = np.linalg.norm(h, axis=-1, keepdims=True)
        h = np.where(norm > 1e-9, h / np.maximum(norm, 1e-12), np.array([1.0, 0.0, 0.0]))
        e = np.cross(boresight, h)
        uh = np.einsum("bpnk,bpk->bpn", unit_s, h)
        ue = np.einsum("bpnk,bpk->bpn", unit_s, e)
        psi = np.arctan2(ue, uh)
        return np.sqrt((np.cos(psi) / self.phi3) ** 2 + (np.sin(psi) / self.theta3) ** 2)
