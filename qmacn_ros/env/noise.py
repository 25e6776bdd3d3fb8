"""Exact samplers and densities of the state noise (GPS) and action noise (wind), section 4-C.

* GPS error per axis: generalized Cauchy density, Eq. (state_noise),
  p(z) = Y / (1 + v^{-1} (|z|/X)^k)^{v + 1/k}, X = [sigma^2 Gamma(1/k)/Gamma(3/k)]^{1/2}.
  With T = (|z|/X)^k / v the magnitude maps to T ~ BetaPrime(1/k, v) = G_a / G_b with
  G_a ~ Gamma(1/k), G_b ~ Gamma(v): |z| = X (v T)^{1/k}, a uniformly random sign. Exact, no rejection.
* Wind speed: Weibull with scale A [m/s] and shape c, p(u) = (c/A)(u/A)^{c-1} exp(-(u/A)^c)
  (the paper's Eq. (action_noise) prints exp(-u c/A) and swaps the names of A and c; see docs).
* Wind direction: the direction the wind blows FROM, clockwise from north, drawn from a wind rose of
  equal sectors centred on 0, 360/S, ...; uniform within the chosen sector.

The models the environment uses are looked up by name in ``NOISE_MODELS`` (end of this module).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from scipy import special


def _gps_scale(k: float, sigma2: float) -> float:
    return math.sqrt(sigma2 * math.exp(math.lgamma(1.0 / k) - math.lgamma(3.0 / k)))


def _check_gps(k: float, v: float, sigma2: float) -> None:
    for name, value in (("k", k), ("v", v), ("sigma2", sigma2)):
        if not value > 0.0:
            raise ValueError(f"gps noise: {name} must be > 0, got {value!r}")


def gps_noise(n: int | tuple[int, ...], rng: np.random.Generator, *, k: float, v: float,
              sigma2: float) -> np.ndarray:
    """Draw samples z of shape ``n`` from p_cy (Eq. state_noise), in the unit of z (that of sqrt(sigma2))."""
    _check_gps(k, v, sigma2)
    shape = (n,) if isinstance(n, int) else tuple(n)
    log_t = np.log(rng.standard_gamma(1.0 / k, size=shape)) - np.log(rng.standard_gamma(v, size=shape))
    magnitude = np.exp(math.log(_gps_scale(k, sigma2)) + (math.log(v) + log_t) / k)
    sign = np.where(rng.random(size=shape) < 0.5, -1.0, 1.0)
    return sign * magnitude


def gps_density(z: np.ndarray | float, *, k: float, v: float, sigma2: float) -> np.ndarray:
    """p_cy(z), Eq. (state_noise)."""
    _check_gps(k, v, sigma2)
    x = _gps_scale(k, sigma2)
    log_y = (math.log(k) - math.log(v) / k + math.lgamma(v + 1.0 / k) - math.log(2.0 * x)
             - math.lgamma(v) - math.lgamma(1.0 / k))
    r = np.abs(np.asarray(z, dtype=float)) / x
    return np.exp(log_y - (v + 1.0 / k) * np.log1p(r**k / v))


def gps_cdf(z: np.ndarray | float, *, k: float, v: float, sigma2: float) -> np.ndarray:
    """CDF of p_cy through the beta-prime map: P(|Z| <= a) = I_{t/(1+t)}(1/k, v), t = (a/X)^k / v."""
    _check_gps(k, v, sigma2)
    z = np.asarray(z, dtype=float)
    t = (np.abs(z) / _gps_scale(k, sigma2)) ** k / v
    half = 0.5 * special.betainc(1.0 / k, v, t / (1.0 + t))
    return 0.5 + np.sign(z) * half


def gps_variance(*, k: float, v: float, sigma2: float) -> float:
    """Var Z = sigma^2 v^{2/k} Gamma(v - 2/k) / Gamma(v) (finite for k v > 2, else inf)."""
    _check_gps(k, v, sigma2)
    if k * v <= 2.0:
        return math.inf
    return sigma2 * math.exp((2.0 / k) * math.log(v) + math.lgamma(v - 2.0 / k) - math.lgamma(v))


def _rose(rose: np.ndarray | tuple[float, ...]) -> np.ndarray:
    p = np.asarray(rose, dtype=float)
    if p.ndim != 1 or p.size == 0 or np.any(p < 0) or not p.sum() > 0:
        raise ValueError("wind rose: needs a 1-D list of non-negative weights with a positive sum")
    return p / p.sum()


def wind(n: int | tuple[int, ...], rng: np.random.Generator, *, scale: float, shape: float,
         rose: np.ndarray | tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Draw wind (speed [m/s], direction_rad it blows FROM, clockwise from north in [0, 2 pi))."""
    if not (scale > 0.0 and shape > 0.0):
        raise ValueError(f"wind: scale and shape must be > 0, got {scale!r}, {shape!r}")
    p = _rose(rose)
    size = (n,) if isinstance(n, int) else tuple(n)
    speed = scale * rng.weibull(shape, size=size)
    width = 2.0 * math.pi / p.size
    sector = np.minimum(np.searchsorted(np.cumsum(p), rng.random(size=size), side="right"), p.size - 1)
    direction = np.mod((sector + rng.random(size=size) - 0.5) * width, 2.0 * math.pi)
    return speed, direction


def wind_speed_density(u: np.ndarray | float, *, scale: float, shape: float) -> np.ndarray:
    """Weibull density (c/A)(u/A)^{c-1} exp(-(u/A)^c) for u >= 0."""
    u = np.asarray(u, dtype=float)
    r = np.maximum(u, 0.0) / scale
    pdf = (shape / scale) * r ** (shape - 1.0) * np.exp(-(r**shape))
    return np.where(u >= 0.0, pdf, 0.0)


def wind_direction_density(direction_rad: np.ndarray | float, *,
                           rose: np.ndarray | tuple[float, ...]) -> np.ndarray:
    """Piecewise-constant density of the direction on [0, 2 pi): weight of its sector / sector width."""
    p = _rose(rose)
    width = 2.0 * math.pi / p.size
    d = np.mod(np.asarray(direction_rad, dtype=float), 2.0 * math.pi)
    sector = np.mod(np.floor(d / width + 0.5).astype(int), p.size)
    return p[sector] / width


def wind_drift(speed: np.ndarray, direction_rad: np.ndarray) -> np.ndarray:
    """Velocity (east, north) [m/s] of air blowing FROM ``direction_rad`` (clockwise from north)."""
    return np.stack([-speed * np.sin(direction_rad), -speed * np.cos(direction_rad)], axis=-1)


# ------------------------------------------------------------------------------------------ registry
# One place for the noise models of the environment: MobileAccessEnv draws through ``draw``, qmacn-env-info
# reports ``summary``, figures plot ``density``. A new model is one NoiseModel and one register_noise_model
# call (plus, if it needs new parameters, fields in NoiseConfig); the profile selects it by name
# (env.noise.state_model / env.noise.action_model). The functions read the parameters they need from the
# (regime-resolved) NoiseConfig by attribute, so this module does not import the config.

NoiseKind = Literal["state", "action"]


@dataclass(frozen=True)
class NoiseModel:
    """A noise model of section 4-C.

    ``kind`` "state": ``draw(noise, rng, steps, n_uavs)`` returns the GPS errors of a whole episode,
    (steps + 1, n_uavs, 2) [m], added to the true positions (s_real = s_ideal + n_s).
    ``kind`` "action": it returns the air velocity of every step, (steps, 2) (east, north) [m/s], shared
    by the fleet; the env drifts each UAV by ``noise.wind_coupling`` x velocity x step_s (a_real = a_ideal
    + n_a). ``summary(noise)`` gives plain figures for ``qmacn-env-info``; ``density(noise)`` gives
    named densities {name: (function of a numpy array, (lo, hi) range to plot)} for figures.
    """

    name: str
    kind: NoiseKind
    draw: Callable[[Any, np.random.Generator, int, int], np.ndarray]
    summary: Callable[[Any], dict[str, float | None]]
    density: Callable[[Any], dict[str, tuple[Callable[[np.ndarray], np.ndarray], tuple[float, float]]]]
    doc: str = ""


NOISE_MODELS: dict[str, NoiseModel] = {}


def register_noise_model(model: NoiseModel) -> NoiseModel:
    """Add ``model`` to the registry (a name may be registered once)."""
    if model.kind not in ("state", "action"):
        raise ValueError(f"noise model {model.name!r}: kind must be 'state' or 'action', got {model.kind!r}")
    if model.name in NOISE_MODELS:
        raise ValueError(f"noise model {model.name!r} is already registered")
    NOISE_MODELS[model.name] = model
    return model


def noise_model(name: str, kind: NoiseKind | None = None) -> NoiseModel:
    """The registered model ``name`` (of ``kind`` if given); unknown: ValueError listing the known."""
    model = NOISE_MODELS.get(name)
    if model is None or (kind is not None and model.kind != kind):
        known = sorted(n for n, m in NOISE_MODELS.items() if kind is None or m.kind == kind)
        what = f"{kind} noise model" if kind else "noise model"
        raise ValueError(f"unknown {what} {name!r} (known: {', '.join(known)})")
    return model


def _gps_law(noise: Any) -> dict[str, float]:
    return {"k": noise.gps_k, "v": noise.gps_v, "sigma2": noise.gps_sigma2}


def _cauchy_draw(noise: Any, rng: np.random.Generator, steps: int, n_uavs: int) -> np.ndarray:
    return noise.gps_unit_m * gps_noise((steps + 1, n_uavs, 2), rng, **_gps_law(noise))


def _cauchy_summary(noise: Any) -> dict[str, float | None]:
    law, unit = _gps_law(noise), noise.gps_unit_m
    rms = unit * math.sqrt(gps_variance(**law))

    def quantile(p: float) -> float:   # of |z| [m]: P(|Z| <= a) = 2 cdf(a) - 1
        from scipy import optimize
        return unit * float(optimize.brentq(lambda a: 2.0 * float(gps_cdf(a, **law)) - 1.0 - p, 0.0, 1e12))

    return {"gps_noise_rms_m": rms if math.isfinite(rms) else None, "gps_noise_median_m": quantile(0.5),
            "gps_noise_p99_m": quantile(0.99)}


def _cauchy_density(noise: Any) -> dict:
    law, unit = _gps_law(noise), noise.gps_unit_m
    return {"gps_error_m": (lambda z: gps_density(np.asarray(z) / unit, **law) / unit,
                            (-3.0 * unit, 3.0 * unit))}


def _weibull_rose_draw(noise: Any, rng: np.random.Generator, steps: int, n_uavs: int) -> np.ndarray:
    speed, direction = wind(steps, rng, scale=noise.wind_scale_mps, shape=noise.wind_shape,
                            rose=noise.wind_rose)
    return wind_drift(speed, direction)


def _weibull_rose_summary(noise: Any) -> dict[str, float | None]:
    mean_speed = noise.wind_scale_mps * math.gamma(1.0 + 1.0 / noise.wind_shape)
    p = _rose(noise.wind_rose)
    centres = np.arange(p.size) * 2.0 * math.pi / p.size
    width = 2.0 * math.pi / p.size
    # mean of the velocity: E[speed] x E[unit vector], uniform within a sector: sinc factor sin(w/2)/(w/2)
    sinc = math.sin(width / 2.0) / (width / 2.0)
    mean_from = np.array([(p * np.sin(centres)).sum(), (p * np.cos(centres)).sum()]) * sinc
    return {"wind_mean_speed_mps": mean_speed,
            "wind_mean_drift_speed_mps": noise.wind_coupling * mean_speed * float(np.hypot(*mean_from)),
            "wind_coupling": noise.wind_coupling}


def _weibull_rose_density(noise: Any) -> dict:
    scale, shape, rose = noise.wind_scale_mps, noise.wind_shape, noise.wind_rose
    return {"wind_speed_mps": (lambda u: wind_speed_density(u, scale=scale, shape=shape), (0.0, 3.0 * scale)),
            "wind_direction_rad": (lambda d: wind_direction_density(d, rose=rose), (0.0, 2.0 * math.pi))}


register_noise_model(NoiseModel(
    "generalized_cauchy", "state", _cauchy_draw, _cauchy_summary, _cauchy_density,
    "Eq. (state_noise): i.i.d. per axis, UAV and step, z in units of gps_unit_m"))
register_noise_model(NoiseModel(
    "weibull_rose", "action", _weibull_rose_draw, _weibull_rose_summary, _weibull_rose_density,
    "Eq. (action_noise): Weibull speed, direction from a wind rose, one wind per step for the fleet"))
