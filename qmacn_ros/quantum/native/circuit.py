"""The ansatz simulated gate by gate in the native kernel, as a differentiable torch op.

``NativeCircuit(ansatz, dtype)`` computes what :class:`~qmacn_ros.quantum.fused.FusedCircuit` computes
(final states, |psi|^2) for one network or a stack of S networks, each with its own inputs. torch
builds the small gate matrices (U3 of every qubit and ring gate: (*S, K, rows, 2, 2)) and the cos/sin of
the half encoding angles under autograd; the kernel applies the K blocks to LANES samples at a time
and, backward, pulls the gradient back gate by gate (recomputing each block from its saved input
state), returning dL/dU3, dL/dring and dL/dcos, dL/dsin, which autograd carries on to the weights
and inputs. No per-run 2^q x 2^q block matrix is built, which is what a stack of many small batches
(the R runs of a batch, 32 samples each) spends most of its time on in the fused engine.

Every sample is computed by the same instruction sequence whatever the batch it is in (its run's
tile of LANES samples starts at the run's first sample), so the kernel gives a run inside a stack
the same numbers as alone (the torch ops around it, cos/sin and the readout, may round differently
for another batch shape); it is single-threaded and deterministic.
"""

from __future__ import annotations

import ctypes

import torch
from torch import Tensor
from torch.autograd.function import once_differentiable

from qmacn_ros.quantum import engine, gates
from qmacn_ros.quantum.circuit import Ansatz
from qmacn_ros.quantum.native import build

_ENCODINGS = {"rx": 0, "ry": 1, "rz": 2}
_FIXED_TARGETS = {"cnot": ((0, 1), (1, 0)), "cz": ((1, 0), (0, -1))}


def _ptr(t: Tensor | None) -> int | None:
    return None if t is None or t.numel() == 0 else t.data_ptr()


class _Spec:
    """The shape arguments of one ansatz for the kernel's C functions (plain values: deep-copyable)."""

    def __init__(self, ansatz: Ansatz, real_dtype: torch.dtype) -> None:
        self.q, self.k, self.c, self.p = ansatz.qubits, ansatz.blocks, ansatz.chunks, len(ansatz.pairs)
        self.dim = 2**self.q
        self.ring = tuple(w for pair in ansatz.pairs for w in pair)  # (control, target) per ring gate
        self.encoding = _ENCODINGS[ansatz.encoding]
        self.init = 1 if ansatz.encoding == "rz" else 0  # RZ on |0> is a phase: Hadamards first
        self.real_dtype = real_dtype
        self.precision = "f64" if real_dtype == torch.float64 else "f32"

    def function(self, name: str) -> ctypes._CFuncPtr:
        """The C function ``qnn_<name>_<precision>`` of the (cached) library."""
        return getattr(build.load(), f"qnn_{name}_{self.precision}")

    def shape_args(self, runs: int, n: int) -> tuple[int | ctypes.Array, ...]:
        ring = (ctypes.c_int * max(1, len(self.ring)))(*self.ring)
        return (self.q, self.k, self.c, self.p, ring, self.encoding, self.init, runs, n)

    def check(self, cs: Tensor, sn: Tensor, u: Tensor, w: Tensor) -> None:
        """The C code trusts these shapes: refuse anything else before the call."""
        runs, n = cs.shape[:2]
        expected = {"cos": (cs, (runs, n, self.c, self.q)), "sin": (sn, (runs, n, self.c, self.q)),
                    "U3": (u, (runs, self.k, self.q, 2, 2, 2)), "ring": (w, (runs, self.k, self.p, 2, 2, 2))}
        for name, (t, shape) in expected.items():
            if tuple(t.shape) != shape or t.dtype != self.real_dtype or t.device.type != "cpu":
                raise ValueError(f"native QNN kernel: {name} must be {self.real_dtype} {shape} on the CPU, "
                                 f"got {t.dtype} {tuple(t.shape)} on {t.device}")


def _forward(spec: _Spec, cs: Tensor, sn: Tensor, ur: Tensor, wr: Tensor,
             keep_states: bool) -> tuple[Tensor, Tensor | None]:
    """Final states (R, n, 2^q, 2) and, with ``keep_states``, the saved block inputs for the backward."""
    runs, n = cs.shape[:2]
    spec.check(cs, sn, ur, wr)
    out = torch.empty((runs, n, spec.dim, 2), dtype=cs.dtype)
    if n == 0:
        return out, None
    saved = None
    if keep_states:
        lanes = build.load().qnn_lanes()
        saved = torch.empty(runs * -(-n // lanes) * spec.k * 2 * spec.dim * lanes, dtype=cs.dtype)
    status = spec.function("forward")(*spec.shape_args(runs, n), _ptr(cs), _ptr(sn), _ptr(ur), _ptr(wr),
                                      _ptr(out), _ptr(saved))
    if status != 0:
        raise RuntimeError(f"native QNN kernel failed (status {status})")
    return out, saved


def _real(m: Tensor) -> Tensor:
    """(..., 2, 2) complex -> (..., 2, 2, 2) contiguous (re, im)."""
    return torch.view_as_real(m.resolve_conj().contiguous()).contiguous()


class _Kernel(torch.autograd.Function):
    @staticmethod
    def forward(ctx, cs: Tensor, sn: Tensor, u: Tensor, w: Tensor, spec: _Spec) -> Tensor:
        # cs, sn (R, n, C, q) real; u (R, K, q, 2, 2), w (R, K, P, 2, 2) complex
        cs, sn, ur, wr = cs.contiguous(), sn.contiguous(), _real(u), _real(w)
        out, saved = _forward(spec, cs, sn, ur, wr, keep_states=True)
        ctx.spec = spec
        ctx.save_for_backward(cs, sn, ur, wr, saved)
        return torch.view_as_complex(out)

    @staticmethod
    @once_differentiable
    def backward(ctx, grad: Tensor) -> tuple[Tensor | None, ...]:
        cs, sn, ur, wr, saved = ctx.saved_tensors
        spec = ctx.spec
        runs, n = cs.shape[:2]
        g_u, g_w = torch.zeros_like(ur), torch.zeros_like(wr)
        inputs = ctx.needs_input_grad[0] or ctx.needs_input_grad[1]  # the angles' gradient, if asked for
        g_cs, g_sn = (torch.zeros_like(cs), torch.zeros_like(sn)) if inputs else (None, None)
        if n > 0:
            g = torch.view_as_real(grad.resolve_conj().contiguous()).to(cs.dtype).contiguous()
            status = spec.function("backward")(*spec.shape_args(runs, n), _ptr(cs), _ptr(sn), _ptr(ur),
                                               _ptr(wr), _ptr(saved), _ptr(g), _ptr(g_u), _ptr(g_w),
                                               _ptr(g_cs), _ptr(g_sn))
            if status != 0:
                raise RuntimeError(f"native QNN kernel backward failed (status {status})")
        return g_cs, g_sn, torch.view_as_complex(g_u), torch.view_as_complex(g_w), None


class NativeCircuit:
    """The native simulator of one :class:`Ansatz` at one complex precision (see the module docstring)."""

    def __init__(self, ansatz: Ansatz, dtype: torch.dtype) -> None:
        lib = build.load()
        if lib is None:
            raise RuntimeError(f"the native QNN kernel is unavailable: {build.unavailable_reason()}")
        if ansatz.qubits > lib.qnn_max_qubits():
            raise ValueError(f"the native QNN kernel supports at most {lib.qnn_max_qubits()} qubits")
        self.ansatz = ansatz
        self.dtype = dtype
        self.real_dtype = torch.float64 if dtype == torch.complex128 else torch.float32
        self._spec = _Spec(ansatz, self.real_dtype)
        fixed = _FIXED_TARGETS.get(ansatz.entangler)
        self._fixed_target = None if fixed is None else torch.tensor(fixed, dtype=dtype)

    def prepare(self, weights: Tensor) -> tuple[Tensor, Tensor]:
        """Gate matrices of weights (*S, K, rows, 3): the qubits' U3s (*S, K, q, 2, 2) and the ring
        gates' targets (*S, K, P, 2, 2)."""
        q, p = self.ansatz.qubits, len(self.ansatz.pairs)
        w = weights.to(self.real_dtype)
        every = gates.u3(w[..., 0], w[..., 1], w[..., 2])
        if self._fixed_target is None:
            return every[..., :q, :, :], every[..., q:, :, :]
        ring = self._fixed_target.expand(*every.shape[:-3], p, 2, 2)
        return every, ring

    def amplitudes(self, prepared: tuple[Tensor, Tensor], angles: Tensor) -> Tensor:
        """Final states (*S, B, 2^q) from :meth:`prepare`'s gates and angles (B, C, q), or (S, B, C, q)
        with one input batch per network of a stack."""
        u, ring = prepared
        stacked = u.dim() == 5
        if not stacked:
            u, ring = u.unsqueeze(0), ring.unsqueeze(0)
        half = 0.5 * angles.to(self.real_dtype)
        if half.dim() == 3:
            half = half.unsqueeze(0).expand(u.shape[0], *half.shape)
        if half.shape[0] != u.shape[0]:
            raise ValueError(f"{u.shape[0]} networks but inputs for {half.shape[0]}")
        cos, sin = torch.cos(half), torch.sin(half)
        u, ring = u.to(self.dtype), ring.to(self.dtype)
        if torch.is_grad_enabled() and any(t.requires_grad for t in (cos, sin, u, ring)):
            psi = _Kernel.apply(cos, sin, u, ring, self._spec)
        else:  # inference: no saved states
            out, _ = _forward(self._spec, cos.contiguous(), sin.contiguous(), _real(u), _real(ring), False)
            psi = torch.view_as_complex(out)
        return psi if stacked else psi[0]

    def probabilities(self, weights: Tensor | None, angles: Tensor,
                      prepared: tuple[Tensor, Tensor] | None = None) -> Tensor:
        """|psi|^2 (*S, B, 2^q); pass :meth:`prepare`'s output as ``prepared`` to skip building the gates."""
        if prepared is None:
            prepared = self.prepare(weights)
        return engine.probabilities(self.amplitudes(prepared, angles))


__all__ = ["NativeCircuit"]
