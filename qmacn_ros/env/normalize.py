"""The normalisation step between the raw Dec-POMDP arrays and the networks (float32).

Observations o_m = [x, y, d_m0 .. d_m(M-1), e_m]:
  x / width, y / height      in [0, 1] (GPS-reported positions may stray slightly outside)
  d_mm' / D_th               in [0, 1]; the "beyond D_th" marker -1 becomes OUT_OF_RANGE = -0.5
  e_m / battery capacity     in [0, 1]
State s = [c_mn, q_mn]:
  c_mn                       in {0, 1}
  q_mn / q_max               in [0, 1], q_max = max(1, log(w_c r_max + w_d)), r_max the top MCS rate
"""

from __future__ import annotations

import numpy as np

from qmacn_ros.env.config import EnvConfig
from qmacn_ros.env.energy import battery_energy_j
from qmacn_ros.env.quality import max_quality

# The normalised "beyond D_th" marker (the raw observation says -1). The quantum actor encodes an input
# x as RX(input_scale * x) (docs/quantum.md); with input_scale = pi the in-range distances [0, 1] take
# the angles [0, pi], and -1 would take -pi, which is RX(pi) up to a global phase: "unseen" would be
# the same state as "at D_th". -0.5 takes -pi/2 = 3 pi/2, the middle of the unused arc (pi, 2 pi): the
# gate fidelity |tr(RX(a)^dag RX(b))/2|^2 = cos^2((a - b)/2) to every in-range angle is then <= 1/2,
# the largest separation any single value can have (docs/environment.md, "Normalisation").
OUT_OF_RANGE = -0.5


def observation_scale(config: EnvConfig) -> np.ndarray:
    """Divisors of each observation entry, (obs_dim,)."""
    w = config.world
    battery = battery_energy_j(config.uav)
    return np.array([w.width_m, w.height_m] + [w.observation_range_m] * w.n_uavs + [battery])


class ObservationNormalizer:
    """:func:`normalize_observations` with the divisors computed once (an agent's per-step path)."""

    def __init__(self, config: EnvConfig) -> None:
        self.scale = observation_scale(config)
        self._distances = slice(2, 2 + config.world.n_uavs)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """Scale raw observations (..., obs_dim) to the documented ranges, float32, same shape."""
        obs = np.asarray(obs, dtype=float)
        if obs.shape[-1] != self.scale.size:
            raise ValueError(f"observations must end with obs_dim = {self.scale.size}, got shape {obs.shape}")
        out = obs / self.scale
        dist = obs[..., self._distances]
        out[..., self._distances] = np.where(dist < 0.0, OUT_OF_RANGE, out[..., self._distances])
        return out.astype(np.float32)


def normalize_observations(obs: np.ndarray, config: EnvConfig) -> np.ndarray:
    """Scale raw observations (..., obs_dim) to the documented ranges, float32, same shape."""
    return ObservationNormalizer(config)(obs)


def state_scale(config: EnvConfig) -> float:
    """q_max, the divisor of the q_mn half of the state."""
    return max_quality(config.traffic, max(config.channel.mcs_rate_mbps))


def canonical_state(state: np.ndarray, n_uavs: int, n_users: int) -> np.ndarray:
    """States (..., 2 M N) with each UAV's row of c_mn and of q_mn sorted in descending order.

    A user is served by at most one UAV and q_mn > 0 exactly where c_mn = 1, so the sorted c row is
    k ones then zeros and the sorted q row holds the same k served users' qualities, best first: the state
    up to a relabelling of the (exchangeable) users (``env.normalize.state_order: canonical``).
    """
    state = np.asarray(state)
    mn = n_uavs * n_users
    lead = state.shape[:-1]
    c = state[..., :mn].reshape(*lead, n_uavs, n_users)
    q = state[..., mn:].reshape(*lead, n_uavs, n_users)
    c, q = -np.sort(-c, axis=-1), -np.sort(-q, axis=-1)
    return np.concatenate([c.reshape(*lead, mn), q.reshape(*lead, mn)], axis=-1)


def normalize_state(state: np.ndarray, config: EnvConfig) -> np.ndarray:
    """Scale raw states (..., 2 M N) to the documented ranges, float32, same shape (users in canonical
    order if ``config.normalize.state_order`` says so)."""
    state = np.asarray(state, dtype=float)
    w = config.world
    mn = w.n_uavs * w.n_users
    if state.shape[-1] != 2 * mn:
        raise ValueError(f"states must end with state_dim = {2 * mn}, got shape {state.shape}")
    out = state.copy()
    out[..., mn:] /= state_scale(config)
    if config.normalize.state_order == "canonical":
        out = canonical_state(out, w.n_uavs, w.n_users)
    return out.astype(np.float32)
