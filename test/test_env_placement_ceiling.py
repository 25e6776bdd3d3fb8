"""The user-blind static placement (best tiling), issue 14 item 5, against geometry derived by hand.

Default profile: the MCS0 footprint radius is r = sqrt(626.4^2 - 100^2) = 618.4 m. Users uniform on the
3 km map: a fleet whose 4 footprints are disjoint and inside the map serves 4 pi r^2 / 9e6 = 0.5339 of
them, and no placement can serve more (the union of 4 discs is at most their summed area). A 2 x 2 tiling
o metres in from the edges is inside for o >= r and disjoint for 3000 - 2 o >= 2 r, o <= 881.6 m.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from qmacn_ros.env import MobileAccessEnv, load_env_config
from qmacn_ros.env.info import derived_figures
from qmacn_ros.env.placement import (
    best_tiling,
    coverage_fraction,
    evaluate_placement,
    footprint_radius_m,
    placement_reference,
    tiling_placement,
    tiling_shape,
)
from qmacn_ros.schema import replace

DEFAULT = "config/default.yaml"
R = math.sqrt(626.396**2 - 100.0**2)


def test_tiling_shapes_and_positions_by_hand():
    shapes = [tiling_shape(m) for m in (1, 2, 3, 4, 6, 9, 12)]
    assert shapes == [(1, 1), (2, 1), (3, 1), (2, 2), (3, 2), (3, 3), (4, 3)]
    cfg = load_env_config(DEFAULT)
    np.testing.assert_array_equal(tiling_placement(cfg, (600.0, 700.0)),
                                  [[600, 700], [2400, 700], [600, 2300], [2400, 2300]])
    with pytest.raises(ValueError, match="offset"):
        tiling_placement(cfg, (1600.0, 700.0))
    three = replace(cfg, "env", world=replace(cfg.world, "env.world", n_uavs=3))
    np.testing.assert_array_equal(tiling_placement(three, (500.0, 900.0)),
                                  [[500, 1500], [1500, 1500], [2500, 1500]])


def test_coverage_fraction_is_the_footprint_area():
    cfg = load_env_config(DEFAULT)
    assert footprint_radius_m(cfg) == pytest.approx(R, abs=0.01)
    one = coverage_fraction(cfg, np.array([[[1500.0, 1500.0]] * 4]), resolution=400)
    assert float(one[0]) == pytest.approx(math.pi * R**2 / 9e6, abs=0.002)             # 0.1334
    corner = coverage_fraction(cfg, np.array([[[0.0, 0.0]] * 4]), resolution=400)
    assert float(corner[0]) == pytest.approx(math.pi * R**2 / 4 / 9e6, abs=0.002)      # a quarter disc


@pytest.mark.slow
def test_best_tiling_finds_the_disjoint_inside_plateau():
    cfg = load_env_config(DEFAULT)
    best = best_tiling(cfg)
    ox, oy = best["offset_xy"]
    for o in (ox, oy):
        assert R - 20.0 <= o <= 3000.0 / 2 - R + 20.0                # within [618, 882] up to the 10 m step
    assert best["expected_support"] == pytest.approx(4 * math.pi * R**2 / 9e6, abs=0.003)
    xy = np.stack([best["uav_xy"], tiling_placement(cfg, (400.0, 400.0)),
                   tiling_placement(cfg, (1000.0, 1000.0))])
    value = coverage_fraction(cfg, xy)
    assert value[0] > value[1] + 0.05 and value[0] > value[2] + 0.03
    lo, hi = best["plateau_m"][0]
    assert lo < R < 881.6 < hi + 20.0


@pytest.mark.slow
def test_tiling_reference_is_user_blind_and_matches_evaluate_placement():
    cfg = load_env_config(DEFAULT)
    seeds = list(range(40))
    ref = placement_reference(cfg, seeds, "tiling")
    assert np.all(ref["uav_xy"] == ref["uav_xy"][0])                   # the same placement in every episode
    info = MobileAccessEnv(cfg, len(seeds)).reset(episode_seeds=seeds).info
    direct = evaluate_placement(cfg, ref["uav_xy"], info.user_xy, info.requested_rate_mbps,
                                info.traffic_class)
    np.testing.assert_array_equal(ref["support_rate"], direct["support_rate"])
    # 40 episodes x 25 users: the mean is the expected 0.534 within sampling error (SE ~ 0.016)
    assert float(ref["support_rate"].mean()) == pytest.approx(0.534, abs=0.05)
    kmeans = placement_reference(cfg, seeds, "kmeans")
    assert float(kmeans["support_rate"].mean()) > float(ref["support_rate"].mean()) + 0.1   # the oracle


@pytest.mark.slow
def test_env_info_reports_the_ceiling_next_to_kmeans_and_the_walk():
    f = derived_figures(load_env_config(DEFAULT), n_seeds=4)
    assert f["tiling_offset_m"][0] == pytest.approx(750.0, abs=140.0)
    assert f["random_walk_support_rate"] < f["tiling_support_rate"] < f["kmeans_support_rate"]
    assert 0.0 < f["tiling_flown_support_rate"] <= f["tiling_support_rate"] + 0.05
    assert f["tiling_expected_support"] == pytest.approx(0.534, abs=0.003)
