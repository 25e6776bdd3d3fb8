"""Throughput of MobileAccessEnv against a bare numpy floor of the same equations, side by side.

For B = 1, 64, 1024 (M = 4, N = 25 from the profile) it measures UAV-steps/s of
  env    MobileAccessEnv.step (actions validated, energy, moves, links, reward, observations,
         state and the full StepInfo),
  floor  one bare function evaluating only the link and energy equations (distances, Eq. Loss,
         association, Eq. radiation for every beam, Eq. interference, SINR, MCS, Eq. quality,
         Eq. reward, energy by action, moves), in the same vectorised formulation and chunking,
with the ratio env/floor (time per step). Interleaved repeats, median. Prints a table and writes
bench/results/env_throughput.json.

    python bench/env_throughput.py [--config config/default.yaml] [--repeats 5]
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time
from pathlib import Path

import numpy as np

from qmacn_ros.env import MobileAccessEnv
from qmacn_ros.env.channel import noise_floor_dbm
from qmacn_ros.env.config import EnvConfig, load_env_config
from qmacn_ros.env.energy import action_power_table

CHUNK = 128
LN10_10 = math.log(10.0) / 10.0


class Floor:
    """Bare evaluation of the link and energy equations for B fleets; no validation, no bookkeeping."""

    def __init__(self, cfg: EnvConfig, env: MobileAccessEnv) -> None:
        ch, tr = cfg.channel, cfg.traffic
        self.cfg = cfg
        self.pl0 = 32.5 + 20 * math.log10(ch.carrier_ghz)
        self.k = 5.0 * ch.path_loss_exponent          # 10 n log10(d) = 5 n log10(d^2)
        self.sig = ch.tx_power_dbm + ch.max_gain_dbi + ch.rx_gain_dbi
        self.itf = ch.tx_power_dbm + ch.max_gain_dbi + ch.rx_gain_dbi - self.pl0
        self.noise_dbm = noise_floor_dbm(ch)
        self.noise_mw = 10 ** (self.noise_dbm / 10)
        self.sens = np.asarray(ch.mcs_sensitivity_dbm)
        self.rates = np.concatenate([[0.0], ch.mcs_rate_mbps])
        self.inv_phi3 = 1.0 / math.radians(ch.beamwidth_az_deg)
        self.tr = tr
        self.energy_table = action_power_table(cfg.uav) * cfg.world.step_s
        self.moves = env._moves
        self.upper = np.array([cfg.world.width_m, cfg.world.height_m])
        self.alt = cfg.world.altitude_m
        info = env.reset(seed=0).info
        self.users = np.concatenate([info.user_xy, np.zeros((*info.user_xy.shape[:2], 1))], axis=2)
        self.req, self.cls = info.requested_rate_mbps, info.traffic_class
        self.xy, self.energy = info.uav_xy.copy(), info.energy_j.copy()

    def step(self, actions: np.ndarray) -> np.ndarray:
        alive = self.energy > 0
        self.energy = self.energy - np.where(alive, np.minimum(self.energy_table[actions], self.energy), 0.0)
        self.xy = np.where(alive[..., None], np.clip(self.xy + self.moves[actions], 0.0, self.upper), self.xy)
        uav = np.concatenate([self.xy, np.full((*self.xy.shape[:2], 1), self.alt)], axis=2)
        return np.concatenate([self._links(uav[i:i + CHUNK], self.users[i:i + CHUNK], alive[i:i + CHUNK],
                                           self.req[i:i + CHUNK], self.cls[i:i + CHUNK])
                               for i in range(0, len(uav), CHUNK)])

    def _links(self, uav, users, alive, req, cls):
        M = uav.shape[1]
        ut = np.ascontiguousarray(users.transpose(0, 2, 1))
        usq = (users * users).sum(-1)[:, None, :]
        d2 = usq - 2.0 * (uav @ ut) + (uav * uav).sum(-1)[:, :, None]
        rx = self.sig - self.pl0 - self.k * np.log10(np.maximum(d2, 1e-6))
        closes = (rx >= self.sens[0]) & alive[:, :, None]
        ncand = closes.sum(1)
        tau = (ncand >= 2).mean(1)
        best = np.where(closes, rx, -np.inf).argmax(1)
        assoc = ncand > 0
        s = np.where(assoc, best, 0)
        src = np.take_along_axis(uav, s[:, :, None], axis=1)
        beam = users - src
        beam /= np.linalg.norm(beam, axis=-1, keepdims=True)
        ds2 = np.maximum(usq - 2.0 * (src @ ut) + (src * src).sum(-1)[:, :, None], 1e-6)
        cos = np.clip((beam @ ut - (beam * src).sum(-1)[:, :, None]) / np.sqrt(ds2), -1.0, 1.0)
        delta = np.arccos(cos) * self.inv_phi3
        g = np.where(delta < 1.0, -12.0 * delta * delta, -12.0 - 15.0 * np.log(np.maximum(delta, 1.0)))
        interf = np.exp((g + self.itf - self.k * np.log10(ds2)) * LN10_10) * (s[:, :, None] != s[:, None, :])
        counts = ((s[:, :, None] == np.arange(M)) & assoc[:, :, None]).sum(1)
        share = np.where(assoc, 1.0 / np.maximum(np.take_along_axis(counts, s, axis=1), 1), 0.0)
        i_mw = np.einsum("bp,bpn->bn", share, interf)
        sig = np.take_along_axis(rx, s[:, None, :], axis=1)[:, 0, :]
        sinr_db = sig - 10.0 * np.log10(self.noise_mw + i_mw)
        mcs = np.searchsorted(self.sens, sinr_db + self.noise_dbm, side="right")
        rate = np.where(assoc, self.rates[mcs], 0.0)
        rate = np.minimum(rate, req)
        q = np.where(cls == 0, 1.0 / (1.0 + np.exp(-self.tr.w_a * (rate - self.tr.w_b))),
                     np.log(self.tr.w_c * rate + self.tr.w_d)) * (rate > 0)
        return self.cfg.reward.weight * q.sum(1) * (1.0 - tau)


def _time(fn, actions: np.ndarray) -> float:
    start = time.perf_counter()
    for a in actions:
        fn(a)
    return (time.perf_counter() - start) / len(actions)


def measure(cfg: EnvConfig, batch: int, steps: int, repeats: int) -> dict:
    env = MobileAccessEnv(cfg, batch_size=batch, seed=0)
    floor = Floor(cfg, env)
    rng = np.random.default_rng(0)
    actions = rng.integers(0, 5, size=(steps, batch, env.n_uavs))
    env_t, floor_t = [], []
    for _ in range(repeats):                 # interleaved, so that load changes hit both alike
        env.reset(seed=0)
        env_t.append(_time(env.step, actions))
        floor_t.append(_time(floor.step, actions))
    te, tf = float(np.median(env_t)), float(np.median(floor_t))
    uav_steps = batch * env.n_uavs
    return {"batch": batch, "steps": steps, "repeats": repeats,
            "env_step_s": te, "floor_step_s": tf, "env_uav_steps_per_s": uav_steps / te,
            "floor_uav_steps_per_s": uav_steps / tf, "env_over_floor": te / tf}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="config/default.yaml")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--out", default="bench/results/env_throughput.json")
    args = parser.parse_args(argv)
    cfg = load_env_config(args.config)
    plan = {1: 150, 64: 60, 1024: 8}         # steps per repeat (< steps_per_episode)
    rows = [measure(cfg, b, min(s, cfg.steps_per_episode), args.repeats) for b, s in plan.items()]
    print(f"{'B':>6} {'env UAV-steps/s':>16} {'floor UAV-steps/s':>18} {'env us/step':>12} "
          f"{'floor us/step':>14} {'env/floor':>10}")
    for r in rows:
        print(f"{r['batch']:>6} {r['env_uav_steps_per_s']:>16.0f} {r['floor_uav_steps_per_s']:>18.0f} "
              f"{r['env_step_s'] * 1e6:>12.1f} {r['floor_step_s'] * 1e6:>14.1f} {r['env_over_floor']:>10.2f}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"config": args.config, "machine": platform.platform(),
                               "python": platform.python_version(), "numpy": np.__version__,
                               "rows": rows}, indent=2) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
