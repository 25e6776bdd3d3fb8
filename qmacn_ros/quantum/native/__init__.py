"""The native (C) statevector kernel of the QMACN ansatz: build.py compiles and loads it, circuit.py
wraps it as a differentiable torch op (docs/quantum.md "Native kernel")."""

from __future__ import annotations

import dataclasses
import warnings

from qmacn_ros.quantum.config import QNNConfig
from qmacn_ros.quantum.native import build
from qmacn_ros.schema import ConfigError

_warned_fallback = False


def uses_native(config: QNNConfig) -> bool:
    """Whether a network of ``config`` runs on the native kernel here: ``native``, or ``auto`` where the
    kernel applies (noise-free, at most NATIVE_MAX_QUBITS qubits) and builds. ``native`` where it does
    not build raises; ``auto`` falls back to the torch engine with one warning per process."""
    global _warned_fallback
    if config.kernel == "torch" or not config.native_applies:
        return False
    if build.load() is not None:
        return True
    reason = build.unavailable_reason()
    if config.kernel == "native":
        raise ConfigError("kernel", f"the native QNN kernel is unavailable: {reason}")
    if not _warned_fallback:
        warnings.warn(f"qmacn_ros: native QNN kernel unavailable ({reason}); using the torch engine",
                      RuntimeWarning, stacklevel=2)
        _warned_fallback = True
    return False


def resolve_kernel(config: QNNConfig) -> QNNConfig:
    """``config`` with ``kernel: auto`` replaced by what runs here (:func:`uses_native`), so a run's
    recorded profile names its engine."""
    if config.kernel != "auto":
        return config
    return dataclasses.replace(config, kernel="native" if uses_native(config) else "torch")


__all__ = ["resolve_kernel", "uses_native"]
