"""The users' quality of service q_mn, Eq. (quality) (not DDS QoS); kappa is the served data rate in Mbps."""

from __future__ import annotations

import numpy as np

from qmacn_ros.env.config import TrafficConfig

VIDEO, GAMING, WEB = 0, 1, 2
TRAFFIC_CLASSES = ("video", "gaming", "web")


def quality(rate_mbps: np.ndarray, traffic_class: np.ndarray, traffic: TrafficConfig) -> np.ndarray:
    """q = 1 / (1 + exp(-w_a (kappa - w_b))) for video, log(w_c kappa + w_d) otherwise (natural log)."""
    rate = np.asarray(rate_mbps, dtype=float)
    video = 1.0 / (1.0 + np.exp(-traffic.w_a * (rate - traffic.w_b)))
    other = np.log(traffic.w_c * rate + traffic.w_d)
    return np.where(np.asarray(traffic_class) == VIDEO, video, other)


def max_quality(traffic: TrafficConfig, max_rate_mbps: float) -> float:
    """Upper bound of q over all classes for rates up to ``max_rate_mbps`` (normalisation constant)."""
    return max(1.0, float(np.log(traffic.w_c * max_rate_mbps + traffic.w_d)))
