"""argparse value types shared by qmacn-train and qmacn-experiment."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable


def _bounded(kind: type, lower: float, strict: bool, what: str) -> Callable[[str], int | float]:
    """An argparse type: a finite ``kind`` value above ``lower`` (``>=`` unless ``strict``)."""

    def parse(text: str) -> int | float:
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        if not math.isfinite(value) or value < lower or (strict and value == lower):
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
        return value

    return parse


positive_int = _bounded(int, 0, True, "a positive integer")
non_negative_int = _bounded(int, 0, False, "an integer >= 0")
positive_float = _bounded(float, 0.0, True, "a positive number")


def add_scale_arguments(parser: argparse.ArgumentParser) -> None:
    """``--uavs M --users N``: override the profile's fleet and user counts (interface.scale.scaled)."""
    parser.add_argument("--uavs", type=positive_int, default=None, metavar="M",
                        help="UAVs (override env.world.n_uavs; the map stays: config/scale*.yaml grow it)")
    parser.add_argument("--users", type=positive_int, default=None, metavar="N",
                        help="users (override env.world.n_users)")
