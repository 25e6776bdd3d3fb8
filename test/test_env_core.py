"""MobileAccessEnv: shapes, determinism, batched == per-episode, energy, reward, noise modes, links."""

import math

import numpy as np
import pytest

from qmacn_ros.env import EnvConfig, MobileAccessEnv, with_noise
from qmacn_ros.env.channel import antenna_gain_db
from qmacn_ros.env.config import ChannelConfig
from qmacn_ros.env.energy import hover_power, travel_power
from qmacn_ros.schema import replace


def short(config=None, **world):
    config = config or EnvConfig()
    world.setdefault("episode_s", 100.0)
    return replace(config, "env", world=replace(config.world, "env.world", **world))


def run(env, actions):
    outs = [env.reset()]
    for a in actions:
        outs.append(env.step(a))
    return outs


def random_actions(env, seed=0):
    rng = np.random.default_rng(seed)
    return rng.integers(0, 5, size=(env.steps_per_episode, env.batch_size, env.n_uavs))


def test_shapes_and_interface():
    env = MobileAccessEnv(short(), batch_size=3, seed=1)
    assert (env.n_uavs, env.n_users, env.n_actions) == (4, 25, 5)
    assert env.obs_dim == 2 + 4 + 1 and env.state_dim == 2 * 4 * 25 and env.steps_per_episode == 10
    out = env.reset()
    assert out.observations.shape == (3, 4, 7) and out.state.shape == (3, 200)
    assert np.all(out.reward == 0) and not out.truncated.any()
    np.testing.assert_allclose(out.info.uav_xy, 1500.0)            # all start at the map centre
    out = env.step(np.zeros((3, 4), dtype=int))
    for name in ("support_rate", "total_qos", "overlap", "reward"):
        arr = getattr(out.info, name, None) if name != "reward" else out.reward
        assert arr.shape == (3,)
    assert out.info.served.shape == (3, 4, 25) and out.info.serving_uav.shape == (3, 25)


def test_same_seed_same_episode_and_different_seed_differs():
    cfg = with_noise(short(), "dual")
    a = MobileAccessEnv(cfg, 2, seed=7)
    b = MobileAccessEnv(cfg, 2, seed=7)
    acts = random_actions(a)
    for oa, ob in zip(run(a, acts), run(b, acts), strict=True):
        np.testing.assert_array_equal(oa.observations, ob.observations)
        np.testing.assert_array_equal(oa.reward, ob.reward)
    c = MobileAccessEnv(cfg, 2, seed=8)
    assert not np.array_equal(c.reset().info.user_xy, a.reset(seed=7).info.user_xy)


@pytest.mark.parametrize("mode", ["none", "dual"])
def test_batched_equals_per_episode(mode):
    cfg = with_noise(short(), mode)
    batch = MobileAccessEnv(cfg, 3, seed=11)
    acts = random_actions(batch, seed=3)
    outs = run(batch, acts)
    seeds = outs[0].info.episode_seed
    for b in range(3):
        single = MobileAccessEnv(cfg, 1, seed=999)
        first = single.reset(episode_seeds=[seeds[b]])
        singles = [first] + [single.step(a[b:b + 1]) for a in acts]
        for ob, os_ in zip(outs, singles, strict=True):
            np.testing.assert_allclose(ob.observations[b], os_.observations[0], rtol=0, atol=1e-9)
            np.testing.assert_allclose(ob.state[b], os_.state[0], rtol=0, atol=1e-12)
            assert ob.reward[b] == pytest.approx(os_.reward[0], abs=1e-12)
            np.testing.assert_array_equal(ob.info.serving_uav[b], os_.info.serving_uav[0])


def test_energy_drains_by_action_and_is_monotone():
    cfg = short()
    env = MobileAccessEnv(cfg, 2, seed=0)
    e0 = env.reset().info.energy_j
    acts = np.zeros((2, 4), dtype=int)
    acts[:, 1:] = [1, 3, 4]
    out = env.step(acts)
    np.testing.assert_allclose(out.info.energy_used_j[:, 0], hover_power(cfg.uav) * 10.0)
    np.testing.assert_allclose(out.info.energy_used_j[:, 1:], travel_power(cfg.uav) * 10.0)
    np.testing.assert_allclose(out.info.energy_j, e0 - out.info.energy_used_j)
    prev = out.info.energy_j
    for a in random_actions(env)[1:]:
        e = env.step(a).info.energy_j
        assert np.all(e <= prev) and np.all(e >= 0)
        prev = e


def test_dead_uavs_give_zero_reward_and_stop():
    cfg = short()
    cfg = replace(cfg, "env", uav=replace(cfg.uav, "env.uav", initial_charge=(0.002, 0.002)))  # < one step
    env = MobileAccessEnv(cfg, 2, seed=0)
    env.reset()
    out = env.step(np.full((2, 4), 1))
    assert not out.info.alive.any() and out.terminated.all()
    assert np.all(out.reward == 0) and np.all(out.info.support_rate == 0)
    np.testing.assert_allclose(out.info.energy_j, 0.0)
    xy = out.info.uav_xy
    out = env.step(np.full((2, 4), 1))
    np.testing.assert_array_equal(out.info.uav_xy, xy)                 # a fallen UAV does not move
    assert np.all(out.info.energy_used_j == 0) and np.all(out.reward == 0)


@pytest.mark.parametrize("form", ["one_minus_tau", "tau"])
def test_reward_is_eq_reward_of_the_reported_state(form):
    cfg = short(width_m=1500.0, height_m=1500.0)
    cfg = replace(cfg, "env", reward=replace(cfg.reward, "env.reward", overlap_form=form),
                  uav=replace(cfg.uav, "env.uav", initial_charge=(0.004, 1.0)))
    env = MobileAccessEnv(cfg, 4, seed=2)
    env.reset()
    saw_overlap = saw_dead = False
    for a in random_actions(env, seed=5):
        out = env.step(a)
        mn = 4 * 25
        c = out.state[:, :mn].reshape(4, 4, 25)
        q = out.state[:, mn:].reshape(4, 4, 25)
        tau = out.info.overlap
        factor = (1 - tau) if form == "one_minus_tau" else tau
        expected = 0.01 * (c * q * out.info.alive[:, :, None]).sum(axis=(1, 2)) * factor
        np.testing.assert_allclose(out.reward, expected, rtol=1e-12)
        np.testing.assert_allclose(out.info.total_qos, (c * q).sum(axis=(1, 2)))
        np.testing.assert_allclose(out.info.support_rate, c.sum(axis=(1, 2)) / 25)
        assert np.all(c.sum(axis=1) <= 1)                              # at most one UAV per user
        assert np.all(c[~out.info.alive] == 0)
        saw_overlap |= bool((tau > 0).any())
        saw_dead |= bool((~out.info.alive).any())
    assert saw_overlap and saw_dead


def test_observation_distances_and_range():
    cfg = short(observation_range_m=250.0)
    env = MobileAccessEnv(cfg, 1, seed=0)
    env.reset()
    out = env.step(np.array([[1, 2, 0, 3]]))   # east, west, stay, north by 200 m
    d = out.observations[0, :, 2:6]
    np.testing.assert_allclose(np.diag(d), 0.0)
    assert d[0, 2] == pytest.approx(200.0) and d[2, 3] == pytest.approx(200.0)
    assert d[0, 1] == -1.0 and d[0, 3] == -1.0                            # 400 m and 283 m > D_th
    np.testing.assert_allclose(d, d.T)
    np.testing.assert_allclose(out.observations[0, :, 0:2], out.info.uav_xy[0])   # no state noise
    np.testing.assert_allclose(out.observations[0, :, 6], out.info.energy_j[0])


def test_moves_and_boundary_clipping():
    env = MobileAccessEnv(short(episode_s=1800.0), 1, seed=0)
    env.reset()
    out = env.step(np.array([[1, 2, 3, 4]]))
    np.testing.assert_allclose(out.info.uav_xy[0], [[1700, 1500], [1300, 1500], [1500, 1700], [1500, 1300]])
    for _ in range(20):
        out = env.step(np.array([[1, 2, 3, 4]]))
    np.testing.assert_allclose(out.info.uav_xy[0], [[3000, 1500], [0, 1500], [1500, 3000], [1500, 0]])


def test_noise_modes():
    base = short()
    acts = random_actions(MobileAccessEnv(base, 2), seed=4)
    modes = ("none", "state", "action")
    runs = {m: run(MobileAccessEnv(with_noise(base, m), 2, seed=3), acts) for m in modes}
    for m in ("state", "action"):
        np.testing.assert_array_equal(runs[m][0].info.user_xy, runs["none"][0].info.user_xy)   # same users
    last = {m: r[-1].info for m, r in runs.items()}
    np.testing.assert_array_equal(last["state"].uav_xy, last["none"].uav_xy)     # GPS noise: true path kept
    assert np.any(last["state"].gps_xy != last["state"].uav_xy)
    np.testing.assert_array_equal(last["none"].gps_xy, last["none"].uav_xy)
    assert np.any(np.abs(last["action"].uav_xy - last["none"].uav_xy) > 1.0)     # the wind drifts the fleet
    assert np.all(last["none"].wind_xy_mps == 0) and np.any(last["action"].wind_xy_mps != 0)


def test_wind_drift_is_coupling_times_wind_times_step():
    cfg = with_noise(short(), "action")
    env = MobileAccessEnv(cfg, 1, seed=0)
    env.reset()
    out = env.step(np.zeros((1, 4), dtype=int))
    expected = 1500.0 + 0.1 * out.info.wind_xy_mps[0] * 10.0
    np.testing.assert_allclose(out.info.uav_xy[0], np.broadcast_to(expected, (4, 2)))


def test_action_validation_and_episode_end():
    env = MobileAccessEnv(short(), 2, seed=0)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros((2, 4), dtype=int))
    env.reset()
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros((1, 4), dtype=int))
    with pytest.raises(ValueError, match=r"\[0, 5\)"):
        env.step(np.full((2, 4), 5))
    with pytest.raises(ValueError, match="integers"):
        env.step(np.full((2, 4), 0.5))
    with pytest.raises(ValueError, match="episode_seeds"):
        env.reset(episode_seeds=[1])
    env.reset()
    for t in range(env.steps_per_episode):
        out = env.step(np.zeros((2, 4), dtype=int))
        assert out.truncated.all() == (t == env.steps_per_episode - 1)
    with pytest.raises(RuntimeError, match="over"):
        env.step(np.zeros((2, 4), dtype=int))


# ---------------------------------------------------------------- an independent scalar link model
def scalar_links(cfg, uav_xyz, user_xyz, request, klass):
    ch = cfg.channel
    M, N = len(uav_xyz), len(user_xyz)

    def loss(d):
        return 32.5 + 20 * math.log10(60) + 20 * math.log10(d)

    rx = [[43 + 3 - loss(math.dist(uav_xyz[m], user_xyz[n])) for n in range(N)] for m in range(M)]
    serving = []
    for n in range(N):
        cands = [m for m in range(M) if rx[m][n] >= -78]
        serving.append(max(cands, key=lambda m: rx[m][n]) if cands else -1)
    tau = sum(1 for n in range(N) if sum(rx[m][n] >= -78 for m in range(M)) >= 2) / N

    def angle(m, a, b):  # angle at UAV m between users a and b
        va = [user_xyz[a][i] - uav_xyz[m][i] for i in range(3)]
        vb = [user_xyz[b][i] - uav_xyz[m][i] for i in range(3)]
        cross = math.sqrt(sum(c * c for c in np.cross(va, vb)))
        return math.atan2(cross, sum(x * y for x, y in zip(va, vb, strict=True)))

    def gain(delta):
        return 19 - 12 * delta**2 if delta < 1 else 19 - 12 - 15 * math.log(delta)

    noise_mw = 10 ** ((-174 + 10 * math.log10(2.16e9) + 15) / 10)
    out = []
    for n in range(N):
        m = serving[n]
        if m < 0:
            out.append((-1, 0.0, 0.0))
            continue
        interf = 0.0
        for mp in range(M):
            users = [k for k in range(N) if serving[k] == mp]
            if mp == m or not users:
                continue
            d = math.dist(uav_xyz[mp], user_xyz[n])
            for k in users:
                g = gain(math.degrees(angle(mp, k, n)) / 10.0)
                interf += 10 ** ((24 + g - loss(d) + 3) / 10) / len(users)
        sinr_db = rx[m][n] - 10 * math.log10(noise_mw + interf)
        level = sinr_db + (-174 + 10 * math.log10(2160e6) + 15)
        rates = [r for s, r in zip(ch.mcs_sensitivity_dbm, ch.mcs_rate_mbps, strict=True) if s <= level]
        if not rates:
            out.append((-1, 0.0, 0.0))
            continue
        rate = min(rates[-1], request[n])
        q = 1 / (1 + math.exp(-0.01 * (rate - 1024))) if klass[n] == 0 else math.log(rate + 1)
        out.append((m, rate, q))
    return out, tau


def test_move_then_outcome_is_step_and_observations_come_first():
    """The sim's two halves (move, outcome) give exactly env.step's output; the order is enforced."""
    config = with_noise(short(), "dual")
    whole, split = MobileAccessEnv(config, seed=3), MobileAccessEnv(config, seed=3)
    actions = random_actions(whole, seed=4)
    whole.reset(episode_seeds=[11])
    split.reset(episode_seeds=[11])
    with pytest.raises(RuntimeError, match="needs a move"):
        split.outcome()
    for a in actions:
        expected = whole.step(a)
        observed = split.move(a)
        with pytest.raises(RuntimeError, match="call outcome"):
            split.move(a)
        np.testing.assert_array_equal(observed.observations, expected.observations)
        np.testing.assert_array_equal(observed.alive, expected.info.alive)
        np.testing.assert_array_equal(observed.gps_xy, expected.info.gps_xy)
        assert observed.truncated[0] == expected.truncated[0]
        assert observed.terminated[0] == expected.terminated[0]
        got = split.outcome()
        for name in ("observations", "state", "reward", "terminated", "truncated"):
            np.testing.assert_array_equal(getattr(got, name), getattr(expected, name), err_msg=name)
        for name in expected.info.__dataclass_fields__:
            np.testing.assert_array_equal(getattr(got.info, name), getattr(expected.info, name), err_msg=name)
    assert expected.truncated[0]
    split.reset(episode_seeds=[11])  # a reset drops a pending move: the next move is allowed
    split.move(actions[0])
    split.reset(episode_seeds=[11])
    whole.reset(episode_seeds=[11])
    np.testing.assert_array_equal(split.move(actions[0]).observations, whole.step(actions[0]).observations)


def test_links_against_an_independent_scalar_model():
    cfg = short(width_m=1200.0, height_m=1200.0, altitude_m=60.0)
    env = MobileAccessEnv(cfg, 3, seed=21)
    env.reset()
    for a in random_actions(env, seed=2)[:4]:
        out = env.step(a)
        for b in range(3):
            i = out.info
            uav = np.concatenate([i.uav_xy[b], i.altitude_m[b][:, None]], axis=1)
            users = np.concatenate([i.user_xy[b], np.zeros((25, 1))], axis=1)
            ref, tau = scalar_links(cfg, uav.tolist(), users.tolist(), i.requested_rate_mbps[b],
                                    i.traffic_class[b])
            assert i.overlap[b] == pytest.approx(tau)
            for n, (m, rate, q) in enumerate(ref):
                assert i.serving_uav[b, n] == m
                assert i.rate_mbps[b, n] == pytest.approx(rate)
                assert i.qos[b, n] == pytest.approx(q, rel=1e-9, abs=1e-12)


def test_interference_limited_link_matches_the_scalar_model():
    from qmacn_ros.env.links import LinkModel

    # Low flight so that UAV 1's beam to user 1 grazes user 0 (2.5 deg off boresight).
    cfg = short(altitude_m=5.0)
    uav = np.array([[0.0, 0.0, 5.0], [120.0, 0.0, 5.0]])
    users = np.array([[30.0, 0.0, 0.0], [70.0, 0.0, 0.0], [0.0, -40.0, 0.0]])
    request, klass = np.array([4000.0, 4000.0, 4000.0]), np.array([2, 2, 2])
    link = LinkModel(cfg).evaluate(uav[None], users[None], np.ones((1, 2), bool), request[None], klass[None])
    ref, tau = scalar_links(cfg, uav.tolist(), users.tolist(), request, klass)
    assert [m for m, _, _ in ref] == [0, 1, 0] and link.serving_uav[0].tolist() == [0, 1, 0]
    np.testing.assert_allclose(link.rate_mbps[0], [r for _, r, _ in ref])
    np.testing.assert_allclose(link.qos[0], [q for _, _, q in ref])
    assert link.overlap[0] == pytest.approx(tau)
    snr_db = 43 + 3 - (32.5 + 20 * math.log10(60) + 20 * math.log10(math.hypot(30, 5))) + 65.6555
    assert link.sinr_db[0, 0] < snr_db - 3.0
    assert link.rate_mbps[0, 0] < 4620.0


def test_elliptic_beam_code_reduces_to_the_circular_one():
    from qmacn_ros.env.links import LinkModel

    cfg = short(width_m=600.0, height_m=600.0, altitude_m=20.0)
    env = MobileAccessEnv(cfg, 2, seed=4)
    env.reset()
    info = env.step(np.array([[1, 2, 3, 4], [0, 1, 2, 3]])).info
    uav = np.concatenate([info.uav_xy, info.altitude_m[..., None]], axis=2)
    users = np.concatenate([info.user_xy, np.zeros((2, 25, 1))], axis=2)
    args = (uav, users, info.alive, info.requested_rate_mbps, info.traffic_class)
    circular = LinkModel(cfg).evaluate(*args)
    general = LinkModel(cfg)
    general.elliptic = True   # force the Sigma_dag path with phi_3 = theta_3
    elliptic = general.evaluate(*args)
    np.testing.assert_allclose(elliptic.sinr_db, circular.sinr_db, rtol=1e-10)
    assert np.any(circular.sinr_db[circular.serving_uav >= 0] < 40)
    wide = replace(cfg, "env", channel=replace(cfg.channel, "env.channel", beamwidth_el_deg=40.0))
    assert not np.allclose(LinkModel(wide).evaluate(*args).sinr_db, circular.sinr_db)


def test_chunked_link_evaluation_equals_per_episode():
    from qmacn_ros.env.links import LinkModel

    cfg = short()
    rng = np.random.default_rng(0)
    B = 300                                   # > one chunk of 128 episodes, with a partial last chunk
    uav = np.concatenate([rng.random((B, 4, 2)) * 3000, np.full((B, 4, 1), 100.0)], axis=2)
    users = np.concatenate([rng.random((B, 25, 2)) * 3000, np.zeros((B, 25, 1))], axis=2)
    alive = rng.random((B, 4)) < 0.8
    req, cls = rng.random((B, 25)) * 1000, rng.integers(0, 3, (B, 25))
    model = LinkModel(cfg)
    full = model.evaluate(uav, users, alive, req, cls)
    for b in (0, 127, 128, 299):
        one = model.evaluate(uav[b:b + 1], users[b:b + 1], alive[b:b + 1], req[b:b + 1], cls[b:b + 1])
        np.testing.assert_array_equal(full.serving_uav[b], one.serving_uav[0])
        np.testing.assert_allclose(full.qos_mn[b], one.qos_mn[0], rtol=1e-12)
        assert full.overlap[b] == one.overlap[0]


def test_reset_with_seed_equals_a_fresh_env():
    cfg = short()
    env = MobileAccessEnv(cfg, 2, seed=0)
    env.reset()
    env.reset()
    again = env.reset(seed=42)
    fresh = MobileAccessEnv(cfg, 2, seed=42).reset()
    np.testing.assert_array_equal(again.info.episode_seed, fresh.info.episode_seed)
    np.testing.assert_array_equal(again.info.user_xy, fresh.info.user_xy)


def test_literal_interference_without_receive_gain_is_3_db_weaker():
    from qmacn_ros.env.links import LinkModel

    cfg = short(altitude_m=5.0)
    literal = replace(cfg, "env", channel=replace(cfg.channel, "env.channel", interference_rx_gain=False))
    uav = np.array([[[0.0, 0.0, 5.0], [120.0, 0.0, 5.0]]])
    users = np.array([[[30.0, 0.0, 0.0], [70.0, 0.0, 0.0]]])
    args = (uav, users, np.ones((1, 2), bool), np.full((1, 2), 4000.0), np.full((1, 2), 2))
    noise_mw = 10 ** (-65.65546 / 10)

    def interference_mw(config):
        link = LinkModel(config).evaluate(*args)
        signal_mw = 10 ** ((46 - (32.5 + 20 * math.log10(60) + 20 * math.log10(math.hypot(30, 5)))) / 10)
        return signal_mw / 10 ** (link.sinr_db[0, 0] / 10) - noise_mw

    assert interference_mw(cfg) / interference_mw(literal) == pytest.approx(10 ** 0.3, rel=1e-4)


def _paper_delta(phi, theta, phi3_deg, theta3_deg):
    """Delta = |Sigma_ddag * Sigma_dag| typed literally from Eq. (radiation) (atan, not atan2)."""
    sig_dd = math.acos(math.cos(phi) * math.cos(theta))
    psi = math.atan(math.tan(theta) / math.sin(phi)) if math.sin(phi) != 0 else math.pi / 2
    sig_d = math.sqrt((math.cos(psi) / math.radians(phi3_deg)) ** 2
                      + (math.sin(psi) / math.radians(theta3_deg)) ** 2)
    return abs(sig_dd * sig_d)


@pytest.mark.parametrize(("phi_deg", "theta_deg"),
                         [(6.0, 4.0), (-6.0, 4.0), (3.0, -9.0), (25.0, 1.0), (0.5, 30.0)])
def test_elliptic_pattern_equals_the_literal_equation(phi_deg, theta_deg):
    ch = replace(ChannelConfig(), "env.channel", beamwidth_az_deg=40.0, beamwidth_el_deg=20.0)
    phi, theta = math.radians(phi_deg), math.radians(theta_deg)
    delta = _paper_delta(phi, theta, 40.0, 20.0)
    expected = 19 - 12 * delta**2 if delta < 1 else 19 - 12 - 15 * math.log(delta)
    assert float(antenna_gain_db(phi, theta, ch)) == pytest.approx(expected, abs=1e-9)


def test_interference_with_unequal_beamwidths_by_hand():
    """UAV A (0, 0, 50) beams at user a (30, 0, 0); victims v served by UAV B see A's beam off boresight
    purely in azimuth, purely in elevation, or both. phi_3 = 40 deg, theta_3 = 20 deg, so a swap of the
    widths or of the planes changes the interference by several dB."""
    from qmacn_ros.env.links import LinkModel

    cfg = short()
    cfg = replace(cfg, "env", channel=replace(cfg.channel, "env.channel", beamwidth_az_deg=40.0,
                                              beamwidth_el_deg=20.0))
    A, a = (0.0, 0.0, 50.0), (30.0, 0.0, 0.0)
    cases = [((30.0, 20.0, 0.0), (30.0, 70.0, 20.0)),    # victim v, UAV B: azimuth offset 18.9 deg
             ((45.0, 0.0, 0.0), (85.0, 0.0, 30.0)),      # elevation offset atan(45/50) - atan(30/50)
             ((40.0, 14.0, 0.0), (40.0, 64.0, 20.0))]    # both
    uav = np.array([[A, B] for _, B in cases])
    users = np.array([[a, v] for v, _ in cases])
    alive = np.ones((3, 2), bool)
    args = (np.full((3, 2), 4000.0), np.full((3, 2), 2))
    link = LinkModel(cfg).evaluate(uav, users, alive, *args)
    assert link.serving_uav.tolist() == [[0, 1]] * 3

    def loss(d):
        return 32.5 + 20 * math.log10(60) + 20 * math.log10(d)

    noise_mw = 10 ** ((-174 + 10 * math.log10(2.16e9) + 15) / 10)
    # Boresight frame of A's beam: b toward a, h horizontal _|_ b (here +y), e = b x h.
    L = math.hypot(30.0, 50.0)
    b, h, e = (30 / L, 0.0, -50 / L), (0.0, 1.0, 0.0), (50 / L, 0.0, 30 / L)
    expected_delta = [math.acos(L / math.hypot(L, 20.0)) / math.radians(40),
                      (math.atan(45 / 50) - math.atan(30 / 50)) / math.radians(20), None]
    for i, (v, B) in enumerate(cases):
        u = [v[k] - A[k] for k in range(3)]
        dist = math.sqrt(sum(x * x for x in u))
        ub, uh, ue = (sum(u[k] * w[k] for k in range(3)) / dist for w in (b, h, e))
        phi, theta = math.atan2(uh, ub), math.asin(ue)                   # azimuth, elevation off boresight
        delta = _paper_delta(phi, theta, 40.0, 20.0)
        if expected_delta[i] is not None:
            assert delta == pytest.approx(expected_delta[i], rel=1e-6)
        gain = 19 - 12 * delta**2 if delta < 1 else 7 - 15 * math.log(delta)
        interf = 10 ** ((24 + gain - loss(dist) + 3) / 10)               # Eq. (interference) + G_Rx
        sinr_db = 46 - loss(math.dist(B, v)) - 10 * math.log10(noise_mw + interf)
        assert link.sinr_db[i, 1] == pytest.approx(sinr_db, abs=1e-9)
        assert link.sinr_db[i, 1] < 46 - loss(math.dist(B, v)) + 65.6555 - 4.0   # interference-limited
    swapped = replace(cfg, "env", channel=replace(cfg.channel, "env.channel", beamwidth_az_deg=20.0,
                                                  beamwidth_el_deg=40.0))
    other = LinkModel(swapped).evaluate(uav, users, alive, *args)
    assert abs(other.sinr_db[0, 1] - link.sinr_db[0, 1]) > 1.0
    assert abs(other.sinr_db[1, 1] - link.sinr_db[1, 1]) > 1.0
    # A dead interferer neither serves nor interferes: the victim's SINR is its SNR.
    dead = LinkModel(cfg).evaluate(uav, users, np.array([[False, True]] * 3), *args)
    for i, (v, B) in enumerate(cases):
        assert dead.sinr_db[i, 1] == pytest.approx(46 - loss(math.dist(B, v)) + 65.65546, abs=1e-4)
        assert dead.serving_uav[i, 0] == 1                             # user a falls to B (in range)


def test_env_gps_error_follows_the_generalized_cauchy_in_its_unit():
    from scipy import stats

    from qmacn_ros.env.noise import gps_cdf

    cfg = with_noise(short(episode_s=600.0), "state")
    nz = cfg.noise
    env = MobileAccessEnv(cfg, 8, seed=5)
    errors = [env.reset().info]
    errors += [env.step(a).info for a in random_actions(env, seed=1)]
    z = np.concatenate([(i.gps_xy - i.uav_xy).ravel() for i in errors]) / 5.0   # gps_unit_m = 5 m
    law = {"k": nz.gps_k, "v": nz.gps_v, "sigma2": nz.gps_sigma2}
    assert stats.kstest(z, lambda x: gps_cdf(x, **law)).pvalue > 1e-3
    assert stats.kstest(z * 5.0, lambda x: gps_cdf(x, **law)).pvalue < 1e-6   # the unit matters


def test_env_wind_follows_weibull_speed_and_rose():
    from scipy import stats

    cfg = with_noise(EnvConfig(), "action")
    env = MobileAccessEnv(cfg, 16, seed=2)
    env.reset()
    winds = np.concatenate([env.step(np.zeros((16, 4), dtype=int)).info.wind_xy_mps for _ in range(180)])
    speed = np.hypot(winds[:, 0], winds[:, 1])
    assert stats.kstest(speed, stats.weibull_min(c=2.29, scale=10.97).cdf).pvalue > 1e-3
    came_from = np.mod(np.arctan2(-winds[:, 0], -winds[:, 1]), 2 * math.pi)     # clockwise from north
    sector = np.mod(np.floor(came_from / (math.pi / 6) + 0.5).astype(int), 12)
    rose = np.asarray(cfg.noise.wind_rose) / sum(cfg.noise.wind_rose)
    assert stats.chisquare(np.bincount(sector, minlength=12), rose * len(sector)).pvalue > 1e-3
