"""The native (C) statevector kernel of the QMACN ansatz: build.py compiles and loads it, circuit.py
wraps it as a differentiable torch op (docs/quantum.md "Native kernel")."""

from __future__ import annotations

import dataclasses

from qmacn_ros.quantum.config import QNNConfig
from qmacn_ros.quantum.native import build


def resolve_kernel(config: QNNConfig) -> QNNConfig:
    """``config`` with ``kernel: auto`` replaced by what runs here: ``native`` where the kernel applies
    (noise-free, at most NATIVE_MAX_QUBITS qubits) and builds, else ``torch`` (so a run's recorded
    profile names its engine)."""
    if config.kernel != "auto":
        return config
    native = config.native_applies and build.load() is not None
    return dataclasses.replace(config, kernel="native" if native else "torch")


__all__ = ["resolve_kernel"]
