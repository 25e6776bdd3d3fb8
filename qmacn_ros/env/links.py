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
from dataclasses import dataclass, fields

import numpy as np

from qmacn_ros.env.channel import noise_floor_dbm
from qmacn_ros.env.config import EnvConfig
from qmacn_ros.env.quality import quality

_DB_TO_LN = math.log(10.0) / 10.0   # 10^(x/10) = exp(x * _DB_TO_LN)
_CHUNK_ELEMENTS = 128 * 25 * 25     # (episodes x N x N) per evaluation chunk: 128 episodes at N = 25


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
        self.tx_dbm = ch.tx_power_dbm

    def evaluate(self, uav_xyz: np.ndarray, user_xyz: np.ndarray, alive: np.ndarray,
                 requested_mbps: np.ndarray, traffic_class: np.ndarray) -> LinkResult:
        """Links for fleets ``uav_xyz`` (B, M, 3), users ``user_xyz`` (B, N, 3), ``alive`` (B, M).

        Large batches are evaluated in chunks of episodes (128 at N = 25; the same arithmetic, but the
        (chunk, N, N) temporaries then stay in cache, which is measurably faster than one pass over B).
        """
        n_batch, n_users = uav_xyz.shape[0], user_xyz.shape[1]
        chunk = max(1, _CHUNK_ELEMENTS // (n_users * n_users))
        if n_batch <= chunk:
            return self._evaluate(uav_xyz, user_xyz, alive, requested_mbps, traffic_class)
        parts = [self._evaluate(uav_xyz[i:i + chunk], user_xyz[i:i + chunk], alive[i:i + chunk],
                                requested_mbps[i:i + chunk], traffic_class[i:i + chunk])
                 for i in range(0, n_batch, chunk)]
        return LinkResult(**{f.name: np.concatenate([getattr(p, f.name) for p in parts])
                             for f in fields(LinkResult)})

    def _evaluate(self, uav_xyz: np.ndarray, user_xyz: np.ndarray, alive: np.ndarray,
                  requested_mbps: np.ndarray, traffic_class: np.ndarray) -> LinkResult:
        B, M, _ = uav_xyz.shape
        N = user_xyz.shape[1]
        b_idx = np.arange(B)[:, None]
        users_t = np.ascontiguousarray(user_xyz.transpose(0, 2, 1))                 # (B, 3, N)
        user_sq = np.einsum("bnk,bnk->bn", user_xyz, user_xyz)[:, None, :]          # (B, 1, N)
        # 3D distances UAV m -> user n from inner products: |u|^2 + |p|^2 - 2 p.u, (B, M, N).
        d2 = uav_xyz @ users_t
        d2 *= -2.0
        d2 += user_sq
        d2 += np.einsum("bmk,bmk->bm", uav_xyz, uav_xyz)[:, :, None]
        loss_db = self.pl0_db + (0.5 * self.exp10) * np.log10(np.maximum(d2, 1e-6))  # Eq. (Loss)
        rx_dbm = self.signal_db - loss_db                                          # boresight Rx
        closes = (rx_dbm >= self.sens[0]) & alive[:, :, None]
        n_cand = closes.sum(axis=1)
        overlap = (n_cand >= 2).sum(axis=1) / n_cand.shape[1]                      # tau
        best = np.where(closes, rx_dbm, -np.inf).argmax(axis=1)                    # (B, N)
        associated = n_cand > 0
        serving = np.where(associated, best, -1)

        # Beam n' of UAV s(n') points at user n'; its geometry toward every user n, arrays (B, N', N),
        # built from inner products so that nothing of size (B, N', N, 3) is materialised.
        s_idx = np.where(associated, best, 0)
        src = uav_xyz[b_idx, s_idx]                                                # (B, N', 3)
        beam = user_xyz - src
        beam /= np.maximum(np.sqrt((beam * beam).sum(-1, keepdims=True)), 1e-3)    # boresight unit vectors
        ds2 = src @ users_t
        ds2 *= -2.0
        ds2 += user_sq
        ds2 += np.einsum("bpk,bpk->bp", src, src)[:, :, None]
        np.maximum(ds2, 1e-6, out=ds2)
        dist_s = np.sqrt(ds2)
        cos_off = beam @ users_t
        cos_off -= np.einsum("bpk,bpk->bp", beam, src)[:, :, None]
        cos_off /= dist_s
        np.minimum(np.maximum(cos_off, -1.0, out=cos_off), 1.0, out=cos_off)
        delta = np.arccos(cos_off)                                                 # Sigma_ddag
        if self.elliptic:
            delta *= self._inverse_width(beam, src, users_t, dist_s)
        else:
            delta *= 1.0 / self.phi3
        # Eq. (radiation) in dB, then Eq. (interference): P_Tx + G(offset) - L(d) (+ G_Rx), in mW.
        near = delta < 1.0
        level_db = np.where(near, -12.0 * delta * delta, -12.0 - 15.0 * np.log(np.maximum(delta, 1.0)))
        level_db += self.tx_dbm + self.interf_rx_db - self.pl0_db + self.gmax
        level_db -= (0.5 * self.exp10) * np.log10(ds2)
        level_db *= _DB_TO_LN
        interf = np.exp(level_db)
        interf *= s_idx[:, :, None] != s_idx[:, None, :]                           # beam n' not from n's UAV
        # Share of airtime of beam n' within its UAV: 1 / |S_m'|.
        counts = ((s_idx[:, :, None] == np.arange(M)) & associated[:, :, None]).sum(axis=1)   # |S_m|
        share = np.where(associated, 1.0 / np.maximum(counts[b_idx, s_idx], 1), 0.0)
        interf_mw = np.einsum("bp,bpn->bn", share, interf)

        sig_dbm = rx_dbm[b_idx, s_idx, np.arange(N)]                               # (B, N)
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
            overlap=overlap,
        )

    def _inverse_width(self, beam: np.ndarray, src: np.ndarray, users_t: np.ndarray,
                       dist_s: np.ndarray) -> np.ndarray:
        """Sigma_dag = sqrt((cos psi / phi_3)^2 + (sin psi / theta_3)^2), psi the roll of the offset
        around the boresight, measured from the beam's horizontal axis (azimuth plane)."""
        up = np.array([0.0, 0.0, 1.0])
        h = np.cross(up, beam)                                                     # horizontal, _|_ beam
        norm = np.linalg.norm(h, axis=-1, keepdims=True)
        h = np.where(norm > 1e-9, h / np.maximum(norm, 1e-12), np.array([1.0, 0.0, 0.0]))  # nadir: x axis
        e = np.cross(beam, h)                                                      # elevation axis
        uh = (h @ users_t - (h * src).sum(-1)[:, :, None]) / dist_s
        ue = (e @ users_t - (e * src).sum(-1)[:, :, None]) / dist_s
        psi = np.arctan2(ue, uh)
        return np.sqrt((np.cos(psi) / self.phi3) ** 2 + (np.sin(psi) / self.theta3) ** 2)
