"""QNNConfig: the ``actor`` and ``critic`` sections of a profile (one dataclass for both)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from qmacn_ros.schema import ConfigError, bounded

MAX_QUBITS = 12
#: Qubit limit of the density-matrix (noise) path: rho has 4**n entries per sample.
MAX_NOISY_QUBITS = 8
#: Qubit limit of the native kernel (MAX_QUBITS of quantum/native/qnn_kernel.c).
NATIVE_MAX_QUBITS = 8

Encoding = Literal["rx", "ry", "rz"]
Entangler = Literal["cu3", "cnot", "cz"]
GradientMethod = Literal["autograd", "parameter_shift"]
Precision = Literal["complex64", "complex128"]
Kernel = Literal["auto", "native", "torch"]


@dataclass(frozen=True)
class QNNConfig:
    """Shape, gradient method and simulation options of one quantum network (docs/quantum.md).

    The circuit has ``layers`` passes over the input; each pass encodes the input chunk by chunk
    (``qubits`` features per chunk) and follows every encoding with one trainable block
    (a U3 on every qubit and a ring of ``entangler`` gates).
    """

    qubits: int = bounded(4, ge=1, le=MAX_QUBITS, doc="number of qubits q")
    layers: int = bounded(3, ge=1, le=64, doc="passes of data re-uploading over the whole input")
    encoding: Encoding = "rx"
    input_scale: float = bounded(math.pi, gt=0.0, doc="encoding angle = input_scale * x [rad]")
    beta: float = bounded(3.0, gt=0.0, doc="output scale beta_a / beta_c of Eqs. (obs:actor)/(obs:critic)")
    entangler: Entangler = "cu3"
    gradient: GradientMethod = "autograd"
    precision: Precision = "complex64"
    shots: int = bounded(0, ge=0, doc="0: exact expectations; S > 0: estimated from S sampled bitstrings")
    depolarizing: float = bounded(0.0, ge=0.0, le=0.75, doc="depolarizing probability after every gate")
    amplitude_damping: float = bounded(0.0, ge=0.0, le=1.0, doc="damping gamma after every gate")
    #: opt-in (default 0: none): each measured bit flips with this probability (quantum/readout.py),
    #: applied to the outcome probabilities, so it needs no density matrix
    readout_error: float = bounded(0.0, ge=0.0, le=0.5, doc="bit-flip probability of every measured qubit")
    init_scale: float = bounded(math.pi, gt=0.0, doc="initial angles uniform in [-init_scale, init_scale]")
    #: noise-free simulator: "native" the C kernel (quantum/native, built with gcc at first use), "torch"
    #: the fused torch engine, "auto" native where it builds, else torch (docs/quantum.md "Native kernel")
    kernel: Kernel = "auto"

    def __post_init__(self) -> None:
        if self.noisy and self.qubits > MAX_NOISY_QUBITS:
            raise ConfigError(
                "qubits",
                f"noise uses a density matrix, limited to {MAX_NOISY_QUBITS} qubits, got {self.qubits}",
            )
        if self.kernel == "native" and not self.native_applies:
            raise ConfigError(
                "kernel",
                f"the native kernel simulates noise-free circuits of at most {NATIVE_MAX_QUBITS} qubits; "
                "use auto or torch for noise or more qubits",
            )

    @property
    def noisy(self) -> bool:
        """Whether a hardware-noise channel is enabled."""
        return self.depolarizing > 0.0 or self.amplitude_damping > 0.0

    @property
    def native_applies(self) -> bool:
        """Whether the native kernel can simulate this network (noise-free, at most NATIVE_MAX_QUBITS)."""
        return not self.noisy and self.qubits <= NATIVE_MAX_QUBITS


__all__ = ["MAX_NOISY_QUBITS", "MAX_QUBITS", "NATIVE_MAX_QUBITS", "QNNConfig"]
