"""The report's figure of the noise densities (paper section 4-C), in both noise regimes.

Every density a noise model of the profile names (qmacn_ros.env.noise ``NoiseModel.density``) is drawn
for the paper regime and the strong one (docs/environment.md "Noise regimes"), with a histogram of the
model's own sampler (``NoiseModel.draw``) where the draw maps onto that density, and the wind drift per
step that the regime's coupling makes of the wind speed.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from qmacn_ros.env.config import NOISE_REGIMES, EnvConfig
from qmacn_ros.env.noise import noise_model

#: histogram samples per density (a few thousand steps of a few UAVs)
SAMPLE_STEPS = 4000
REGIME_STYLES = {"paper": "-", "strong": "--"}
BINS = 60


def _samples(name: str, draw: np.ndarray) -> np.ndarray | None:
    """The draws that the named density describes (None: no histogram for it)."""
    if name == "gps_error_m":
        return draw.reshape(-1)                                  # every axis of every UAV and step
    if name == "wind_speed_mps":
        return np.hypot(draw[:, 0], draw[:, 1])
    if name == "wind_direction_rad":                              # the direction the wind blows from
        return np.mod(np.arctan2(-draw[:, 0], -draw[:, 1]), 2.0 * np.pi)
    return None


def noise_figure(env: EnvConfig, seed: int) -> Any:
    """A matplotlib figure: one panel per density, both regimes, plus the wind drift per step."""
    import matplotlib.pyplot as plt

    models = [noise_model(env.noise.state_model, "state"), noise_model(env.noise.action_model, "action")]
    names = [name for m in models for name in m.density(env.noise.active())]
    fig, axes = plt.subplots(1, len(names) + 1, figsize=(4.2 * (len(names) + 1), 3.6))
    for regime in NOISE_REGIMES:
        noise = dataclasses.replace(env.noise, regime=regime).active()
        rng = np.random.default_rng(seed)
        for model in models:
            draw = model.draw(noise, rng, SAMPLE_STEPS, env.world.n_uavs)
            for name, (pdf, (lo, hi)) in model.density(noise).items():
                ax = axes[names.index(name)]
                x = np.linspace(lo, hi, 400)
                y = pdf(x)
                ax.plot(x, y, REGIME_STYLES[regime], label=f"{regime} regime, density")
                if y.max() > 50.0 * np.median(y):    # a sharp peak with heavy tails (the GPS law): log scale
                    ax.set_yscale("log")
                values = _samples(name, draw)
                if values is not None:   # density over all draws: the tails outside [lo, hi] keep their mass
                    inside = values[(values >= lo) & (values <= hi)]
                    ax.hist(inside, bins=BINS, range=(lo, hi), alpha=0.3, label=f"{regime} regime, sampler",
                            weights=np.full(inside.size, BINS / (values.size * (hi - lo))))
                ax.set_title(name)
            if model.kind == "action":
                drift = noise.wind_coupling * np.hypot(draw[:, 0], draw[:, 1]) * env.world.step_s
                axes[-1].hist(drift, bins=60, density=True, alpha=0.4,
                              label=f"{regime}: coupling {noise.wind_coupling:g}")
    axes[-1].set_title(f"wind drift per {env.world.step_s:g} s step [m]")
    for ax in axes:
        ax.legend(fontsize=6)
    fig.suptitle("Noise of section 4-C: densities and the samplers' draws, paper and strong regimes")
    return fig
