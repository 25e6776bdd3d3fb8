"""The batched mobile-access Dec-POMDP (sections 4, 5-A): B independent episodes stepped with array code.

B = 1 (the ROS simulator node) and large B (offline training) run the same code. ``step`` is
``move`` (apply the joint action; the next observations, which need no link model) followed by
``outcome`` (links, reward, state, metrics); the simulator node calls the two halves itself so that
it can publish the observations before it evaluates the links. Each episode b
draws everything random (users, traffic, initial charge, the whole episode's GPS and wind noise)
at reset from its own ``episode_seed``, so an episode replays identically alone or inside any batch
(``reset(episode_seeds=[...])``) and independently of the actions taken. No auto-reset: every
episode of a batch ends after ``steps_per_episode`` steps (``truncated`` for all, Gymnasium's time limit;
``terminated`` marks an episode whose batteries are all empty, an absorbing state), then call ``reset``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from qmacn_ros.env.config import EnvConfig
from qmacn_ros.env.energy import action_power_table, battery_energy_j
from qmacn_ros.env.links import LinkModel
from qmacn_ros.env.noise import noise_model

N_ACTIONS = 5
# Action index -> unit move (east, north): 0 hover, 1 +x, 2 -x, 3 +y, 4 -y (= qmacn_msgs/Move).
MOVES = np.array([[0.0, 0.0], [1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])


@dataclass(frozen=True)
class StepInfo:
    """Per-step metrics and ground truth (numpy, leading batch dimension B)."""

    support_rate: np.ndarray         # (B,) share of users served
    total_qos: np.ndarray            # (B,) sum_mn c_mn q_mn
    overlap: np.ndarray              # (B,) tau
    uav_xy: np.ndarray               # (B, M, 2) true position [m]
    gps_xy: np.ndarray               # (B, M, 2) GPS-reported position [m]
    altitude_m: np.ndarray           # (B, M)
    energy_j: np.ndarray             # (B, M) residual battery energy
    energy_used_j: np.ndarray        # (B, M) energy drawn this step
    alive: np.ndarray                # (B, M) bool, 1(e_m)
    user_xy: np.ndarray              # (B, N, 2)
    traffic_class: np.ndarray        # (B, N) int: 0 video, 1 gaming, 2 web
    requested_rate_mbps: np.ndarray  # (B, N)
    serving_uav: np.ndarray          # (B, N) int, -1 none
    rate_mbps: np.ndarray            # (B, N) delivered (MCS, capped by the request)
    shannon_mbps: np.ndarray         # (B, N) Shannon capacity of the associated link
    sinr_db: np.ndarray              # (B, N), -inf unassociated
    qos: np.ndarray                  # (B, N)
    served: np.ndarray               # (B, M, N) bool c_mn
    wind_xy_mps: np.ndarray          # (B, 2) wind velocity (east, north), 0 without action noise
    step: np.ndarray                 # (B,) int, steps taken in the episode
    episode_seed: np.ndarray         # (B,) int, replays the episode alone


@dataclass(frozen=True)
class Observed:
    """What ``move`` returns: the part of a step's output that needs no link evaluation."""

    observations: np.ndarray  # (B, M, obs_dim) raw o_m = [x, y, d_m0 .. d_m(M-1), e_m]
    gps_xy: np.ndarray        # (B, M, 2) GPS-reported positions (the observations' first two entries)
    alive: np.ndarray         # (B, M) bool, 1(e_m)
    terminated: np.ndarray    # (B,) bool: every battery empty (absorbing)
    truncated: np.ndarray     # (B,) bool: time limit reached


@dataclass(frozen=True)
class StepOutput:
    """What ``reset`` and ``step`` return (numpy, leading batch dimension B)."""

    observations: np.ndarray  # (B, M, obs_dim) raw o_m = [x, y, d_m0 .. d_m(M-1), e_m]
    state: np.ndarray         # (B, 2 M N) raw s = [c_mn (M x N, row-major), q_mn (M x N)]
    reward: np.ndarray        # (B,)
    terminated: np.ndarray    # (B,) bool: absorbing, every battery empty (Gymnasium's terminated)
    truncated: np.ndarray     # (B,) bool: time limit reached, the same step for the whole batch (truncated)
    info: StepInfo


class MobileAccessEnv:
    """B episodes of M UAVs serving N ground users; see the module docstring and docs/environment.md."""

    n_actions = N_ACTIONS

    def __init__(self, config: EnvConfig, batch_size: int = 1, seed: int = 0) -> None:
        if not isinstance(config, EnvConfig):
            raise TypeError(f"config must be an EnvConfig, got {type(config).__name__}")
        if isinstance(batch_size, bool) or not isinstance(batch_size, (int, np.integer)) or batch_size < 1:
            raise ValueError(f"batch_size must be a positive integer, got {batch_size!r}")
        self.config = config
        self.batch_size = int(batch_size)
        w = config.world
        self.n_uavs, self.n_users = w.n_uavs, w.n_users
        self.obs_dim, self.state_dim = config.obs_dim, config.state_dim
        self.steps_per_episode = config.steps_per_episode
        self.battery_j = battery_energy_j(config.uav)
        self._links = LinkModel(config)
        self._step_energy = action_power_table(config.uav, N_ACTIONS) * w.step_s   # J per action
        self._moves = MOVES * (config.uav.speed_mps * w.step_s)
        self._upper = np.array([w.width_m, w.height_m])
        self._master = np.random.default_rng(seed)
        self._coupling = config.noise.active().wind_coupling   # the regime's (docs/environment.md "Noise")
        self._t = -1  # no episode yet
        self._pending: tuple[Observed, np.ndarray, np.ndarray] | None = None  # moved, outcome not taken

    # ---------------------------------------------------------------- episodes
    def reset(self, seed: int | None = None, *, episode_seeds: np.ndarray | list[int] | None = None,
              start_xy: np.ndarray | None = None) -> StepOutput:
        """Start B new episodes. ``seed`` reseeds the env's seed stream; ``episode_seeds`` (B ints) fixes
        each episode directly (an episode is a pure function of its episode seed). ``start_xy`` ((M, 2)
        or (B, M, 2) [m], on the map) replaces the map centre as the start (reference placements)."""
        if seed is not None:
            self._master = np.random.default_rng(seed)
        B, M, N, T = self.batch_size, self.n_uavs, self.n_users, self.steps_per_episode
        if episode_seeds is None:
            seeds = self._master.integers(0, 2**63 - 1, size=B, dtype=np.int64)
        else:
            seeds = np.asarray(episode_seeds, dtype=np.int64).reshape(-1)
            if seeds.shape != (B,) or np.any(seeds < 0):
                raise ValueError(f"episode_seeds must be {B} non-negative integers, got {episode_seeds!r}")
        cfg, w, tr, nz = self.config, self.config.world, self.config.traffic, self.config.noise.active()
        state_model = noise_model(nz.state_model, "state")
        action_model = noise_model(nz.action_model, "action")
        self._user_xy = np.empty((B, N, 2))
        self._class = np.empty((B, N), dtype=np.int64)
        self._request = np.empty((B, N))
        charge = np.empty((B, M))
        self._gps = np.zeros((B, T + 1, M, 2))
        self._wind = np.zeros((B, T, 2))
        probs = np.asarray(tr.class_probabilities) / sum(tr.class_probabilities)
        bounds = np.array([tr.video_rate_mbps, tr.gaming_rate_mbps, tr.web_rate_mbps])
        for b, s in enumerate(seeds):
            streams = np.random.SeedSequence(int(s)).spawn(3)
            world_rng, gps_rng, wind_rng = (np.random.default_rng(c) for c in streams)
            self._user_xy[b] = world_rng.random((N, 2)) * self._upper
            self._class[b] = world_rng.choice(3, size=N, p=probs)
            lo, hi = bounds[self._class[b]].T
            self._request[b] = lo + (hi - lo) * world_rng.random(N)
            lo_c, hi_c = cfg.uav.initial_charge
            charge[b] = lo_c + (hi_c - lo_c) * world_rng.random(M)
            if nz.state_noise:   # section 4-C: n_s on x and y, Eq. (state_noise) by default
                self._gps[b] = state_model.draw(nz, gps_rng, T, M)
            if nz.action_noise:  # section 4-C: n_a, one wind per step shared by the episode's fleet
                self._wind[b] = action_model.draw(nz, wind_rng, T, M)
        self._seeds = seeds
        self._user_xyz = np.concatenate([self._user_xy, np.zeros((B, N, 1))], axis=2)
        if start_xy is None:
            self._xy = np.broadcast_to(self._upper / 2.0, (B, M, 2)).copy()   # all start at the map centre
        else:
            xy = np.asarray(start_xy, dtype=float)
            if xy.shape not in ((M, 2), (B, M, 2)) or np.any(xy < 0.0) or np.any(xy > self._upper):
                raise ValueError(f"start_xy must be (M, 2) or (B, M, 2) positions on the map, got {xy.shape}")
            self._xy = np.broadcast_to(xy, (B, M, 2)).copy()
        self._alt = np.full((B, M), w.altitude_m)
        self._energy = charge * self.battery_j
        self._t = 0
        self._pending = None
        return self._output(self._observe(), np.zeros((B, M)), np.zeros((B, 2)), reward_zero=True)

    def step(self, actions: np.ndarray) -> StepOutput:
        """Apply one joint action per episode, ``actions`` (B, M) ints in [0, 5): ``move`` + ``outcome``."""
        self.move(actions)
        return self.outcome()

    def move(self, actions: np.ndarray) -> Observed:
        """First half of :meth:`step`: apply the joint action, return the next observations.

        :meth:`outcome` must follow before the next ``move``.
        """
        if self._t < 0:
            raise RuntimeError("call reset() before step()")
        if self._pending is not None:
            raise RuntimeError("call outcome() after move() before the next move")
        if self._t >= self.steps_per_episode:
            raise RuntimeError("the episode is over (truncated: time limit); call reset()")
        a = self._check_actions(actions)
        alive = self._energy > 0.0
        # Eqs. (hovering)/(round-trip traveling): energy by the action taken, never below zero.
        used = np.where(alive, np.minimum(self._step_energy[a], self._energy), 0.0)
        self._energy = self._energy - used
        wind_xy = self._wind[:, self._t, :]                                     # zero without action noise
        # a_real = a_ideal + n_a: the wind drifts the UAV by coupling * wind velocity * step length.
        drift = wind_xy * (self._coupling * self.config.world.step_s)
        move = self._moves[a] + drift[:, None, :]
        self._xy = np.where(alive[..., None], np.clip(self._xy + move, 0.0, self._upper), self._xy)
        self._t += 1
        observed = self._observe()
        self._pending = (observed, used, wind_xy)
        return observed

    def outcome(self) -> StepOutput:
        """Second half of :meth:`step`: links, reward, state and metrics of the state ``move`` reached."""
        if self._pending is None:
            raise RuntimeError("outcome() needs a move() first")
        observed, used, wind_xy = self._pending
        self._pending = None
        return self._output(observed, used, wind_xy, reward_zero=False)

    # ---------------------------------------------------------------- internals
    def _check_actions(self, actions: np.ndarray) -> np.ndarray:
        a = np.asarray(actions)
        if a.shape != (self.batch_size, self.n_uavs):
            raise ValueError(f"actions must have shape {(self.batch_size, self.n_uavs)}, got {a.shape}")
        if a.dtype.kind not in "iu":
            if a.dtype.kind == "f" and np.all(np.isfinite(a)) and np.all(a == np.round(a)):
                a = a.astype(np.int64)
            else:
                raise ValueError(f"actions must be integers, got dtype {a.dtype}")
        if a.size and (a.min() < 0 or a.max() >= N_ACTIONS):
            raise ValueError(f"actions must be in [0, {N_ACTIONS}), got values {np.unique(a).tolist()}")
        return a

    def _observe(self) -> Observed:
        """o_m of every UAV for the current positions and energies (section 5-A Observations)."""
        B, M = self.batch_size, self.n_uavs
        alive = self._energy > 0.0
        gps_xy = self._xy + self._gps[:, self._t]                           # s_real = s_ideal + n_s
        obs = np.empty((B, M, self.obs_dim))
        obs[:, :, 0:2] = gps_xy
        d = np.sqrt(((gps_xy[:, :, None, :] - gps_xy[:, None, :, :]) ** 2).sum(axis=-1))
        obs[:, :, 2:2 + M] = np.where(d <= self.config.world.observation_range_m, d, -1.0)
        obs[:, :, 2 + M] = self._energy
        return Observed(observations=obs, gps_xy=gps_xy, alive=alive,
                        terminated=~alive.any(axis=1),
                        truncated=np.full(B, self._t >= self.steps_per_episode))

    def _output(self, observed: Observed, used: np.ndarray, wind_xy: np.ndarray, *, reward_zero: bool
                ) -> StepOutput:
        B, M, N = self.batch_size, self.n_uavs, self.n_users
        alive = observed.alive
        uav_xyz = np.concatenate([self._xy, self._alt[..., None]], axis=2)
        link = self._links.evaluate(uav_xyz, self._user_xyz, alive, self._request, self._class)
        c = link.served
        per_uav = link.qos_mn.sum(axis=2)                  # sum_n c_mn q_mn (q_mn is 0 where c_mn is 0)
        total_qos = per_uav.sum(axis=1)
        contrib = (per_uav * alive).sum(axis=1)                             # ... times 1(e_m), Eq. (reward)
        tau = link.overlap
        factor = 1.0 - tau if self.config.reward.overlap_form == "one_minus_tau" else tau
        reward = np.zeros(B) if reward_zero else self.config.reward.weight * contrib * factor
        state = np.concatenate([c.reshape(B, M * N).astype(float), link.qos_mn.reshape(B, M * N)], axis=1)
        info = StepInfo(
            support_rate=(link.serving_uav >= 0).sum(axis=1) / N, total_qos=total_qos, overlap=tau,
            uav_xy=self._xy.copy(), gps_xy=observed.gps_xy, altitude_m=self._alt.copy(),
            energy_j=self._energy.copy(),
            energy_used_j=used, alive=alive, user_xy=self._user_xy, traffic_class=self._class,
            requested_rate_mbps=self._request, serving_uav=link.serving_uav, rate_mbps=link.rate_mbps,
            shannon_mbps=link.shannon_mbps, sinr_db=link.sinr_db, qos=link.qos, served=c,
            wind_xy_mps=wind_xy, step=np.full(B, self._t), episode_seed=self._seeds.copy(),
        )
        return StepOutput(observations=observed.observations, state=state, reward=reward,
                          terminated=observed.terminated, truncated=observed.truncated, info=info)
