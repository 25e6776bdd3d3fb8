"""The report's controls table (one ingredient per claim, its own Holm correction) and ceiling table."""

from __future__ import annotations

import numpy as np
from test_report_strong import _run

from qmacn_ros.experiments.aggregate import Results
from qmacn_ros.experiments.controls import INGREDIENT_CLAIMS, ceiling_rows, ingredient_claims
from qmacn_ros.experiments.report import claims_table, fmt
from qmacn_ros.interface.benchmarks import LABELS


def test_ingredient_claims_cover_only_finished_pairs_and_are_paired(tmp_path):
    specs = []
    for seed in (0, 1, 2):
        specs.append(_run(tmp_path, "qmacn", seed, 0.5 + 0.05 * seed, 0.2))
        specs.append(_run(tmp_path, "qmacn_constant_critic", seed, 0.3 + 0.05 * seed, 0.2))
        specs.append(_run(tmp_path, "cmarl", seed, 0.3 + 0.04 * seed, 0.2))
    results = Results(tmp_path, specs)
    claims = ingredient_claims(results, 0.5)
    # qmacn > constant critic is the only claim with both runs present (the others need controls not run)
    assert [c[0] for c in claims] == [
        f"a learned critic over a constant baseline, quantum actors ({LABELS['qmacn']} > "
        f"{LABELS['qmacn_constant_critic']})"]
    row = claims_table(claims)[2]
    assert "**holds**" in row and "paired t / Wilcoxon, 3 pairs" in row     # +0.2 on every seed


def test_every_ingredient_claim_names_benchmarks_that_exist():
    for _, a, b in INGREDIENT_CLAIMS:
        assert a in LABELS and b in LABELS and a != b


def test_ceiling_rows_share_of_the_ceiling(tmp_path):
    specs = [_run(tmp_path, "qmacn", seed, 0.4 + 0.1 * seed, 0.2) for seed in (0, 1)]
    rows = ceiling_rows(Results(tmp_path, specs), 0.5, 0.7, fmt)
    qmacn = next(r for r in rows if r.startswith(f"| {LABELS['qmacn']} |"))
    cells = [c.strip() for c in qmacn.split("|")]
    assert cells[3] == "90%" and cells[4] == "100%"            # mean 0.45 / 0.5; best seed 0.5 / 0.5
    assert rows[-1].startswith("| k-means (an oracle), static | 0.7 | 140%")


def test_ceiling_rows_label_the_study_runs(tmp_path):
    specs = [_run(tmp_path, name, 0, 0.4, 0.2) for name in ("cmarl_w16", "qmacn_lr0.01", "cmarl")]
    labels = [r.split("|")[1].strip() for r in ceiling_rows(Results(tmp_path, specs), 0.5, None, fmt)[2:]]
    assert labels == ["CMARL, hidden width 16", "QMACN, actor lr 0.01", LABELS["cmarl"],
                      "best user-blind tiling (the ceiling), static"]


def test_noise_figure_draws_every_density_in_both_regimes():
    import matplotlib

    matplotlib.use("Agg")
    from qmacn_ros.experiments.noise_figure import noise_figure
    from qmacn_ros.interface.profile import load_config

    env = load_config("config/default.yaml").env
    fig = noise_figure(env, 0)
    titles = [ax.get_title() for ax in fig.axes]
    assert titles[:3] == ["gps_error_m", "wind_speed_mps", "wind_direction_rad"]
    assert titles[3].startswith("wind drift per")
    gps = fig.axes[0]
    assert len(gps.lines) == 2                          # the paper and the strong regime's density
    # the strong regime's GPS law is wider: less density at 0, more in the tails
    paper, strong = (line.get_ydata() for line in gps.lines)
    assert strong.max() < paper.max()
    # the sampler's histogram (a density over all draws) lies on the density curve: wind speed panel
    speed = fig.axes[1]
    x, pdf = speed.lines[0].get_xdata(), speed.lines[0].get_ydata()
    bars = speed.patches[:60]                           # the paper regime's histogram
    centres = np.array([b.get_x() + b.get_width() / 2 for b in bars])
    heights = np.array([b.get_height() for b in bars])
    expected = np.interp(centres, x, pdf)
    assert np.abs(heights - expected).sum() * bars[0].get_width() < 0.1     # L1 distance of the densities
