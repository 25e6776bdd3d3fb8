"""Gate matrices as torch tensors, batched over the leading dimensions of their angles.

Conventions (the same as PennyLane and OpenQASM 2.0's qelib1.inc):
RX(t) = exp(-i t X / 2), RY(t) = exp(-i t Y / 2), RZ(t) = exp(-i t Z / 2),
U3(t, p, l) = [[cos(t/2), -e^{il} sin(t/2)], [e^{ip} sin(t/2), e^{i(p+l)} cos(t/2)]]
            = P(p) RY(t) P(l) with P(a) = diag(1, e^{ia}),
controlled gates are block-diagonal diag(I, U) in the (control, target) basis |c t>.
"""

from __future__ import annotations

import torch
from torch import Tensor


def _c(re: Tensor, im: Tensor) -> Tensor:
    return torch.complex(re, im)


def _mat(a: Tensor, b: Tensor, c: Tensor, d: Tensor) -> Tensor:
    """Stack four (...,) complex tensors into (..., 2, 2) [[a, b], [c, d]]."""
    return torch.stack((torch.stack((a, b), -1), torch.stack((c, d), -1)), -2)


def rx(theta: Tensor) -> Tensor:
    """RX(theta): (..., 2, 2)."""
    c, s = torch.cos(theta / 2), torch.sin(theta / 2)
    z = torch.zeros_like(c)
    return _mat(_c(c, z), _c(z, -s), _c(z, -s), _c(c, z))


def ry(theta: Tensor) -> Tensor:
    """RY(theta): (..., 2, 2)."""
    c, s = torch.cos(theta / 2), torch.sin(theta / 2)
    z = torch.zeros_like(c)
    return _mat(_c(c, z), _c(-s, z), _c(s, z), _c(c, z))


def rz(theta: Tensor) -> Tensor:
    """RZ(theta): (..., 2, 2)."""
    c, s = torch.cos(theta / 2), torch.sin(theta / 2)
    z = torch.zeros_like(c)
    return _mat(_c(c, -s), _c(z, z), _c(z, z), _c(c, s))


def u3(theta: Tensor, phi: Tensor, lam: Tensor) -> Tensor:
    """U3(theta, phi, lambda) of qelib1.inc: (..., 2, 2)."""
    c, s = torch.cos(theta / 2), torch.sin(theta / 2)
    cl, sl, cp, sp = torch.cos(lam), torch.sin(lam), torch.cos(phi), torch.sin(phi)
    cpl, spl = torch.cos(phi + lam), torch.sin(phi + lam)
    re = torch.stack((c, -cl * s, cp * s, cpl * c), -1)
    im = torch.stack((torch.zeros_like(c), -sl * s, sp * s, spl * c), -1)
    return torch.complex(re, im).reshape(*c.shape, 2, 2)


def controlled(u: Tensor) -> Tensor:
    """diag(I, U): (..., 4, 4) for a (..., 2, 2) target matrix U (control is the first wire)."""
    eye = torch.eye(2, dtype=u.dtype, device=u.device).expand_as(u)
    zero = torch.zeros_like(u)
    return torch.cat((torch.cat((eye, zero), -1), torch.cat((zero, u), -1)), -2)


def cu3(theta: Tensor, phi: Tensor, lam: Tensor) -> Tensor:
    """Controlled-U3 (with U3's phases, as TorchQuantum's CU3): (..., 4, 4)."""
    return controlled(u3(theta, phi, lam))


def crx(theta: Tensor) -> Tensor:
    """Controlled-RX: (..., 4, 4)."""
    return controlled(rx(theta))


def cry(theta: Tensor) -> Tensor:
    """Controlled-RY: (..., 4, 4)."""
    return controlled(ry(theta))


def crz(theta: Tensor) -> Tensor:
    """Controlled-RZ: (..., 4, 4)."""
    return controlled(rz(theta))


def cnot(dtype: torch.dtype = torch.complex64) -> Tensor:
    """CNOT (control first): (4, 4)."""
    m = torch.zeros(4, 4, dtype=dtype)
    m[0, 0] = m[1, 1] = m[2, 3] = m[3, 2] = 1
    return m


def cz(dtype: torch.dtype = torch.complex64) -> Tensor:
    """CZ: (4, 4)."""
    return torch.diag(torch.tensor([1, 1, 1, -1], dtype=dtype))


HADAMARD = [[2**-0.5, 2**-0.5], [2**-0.5, -(2**-0.5)]]

__all__ = ["HADAMARD", "cnot", "controlled", "crx", "cry", "crz", "cu3", "cz", "rx", "ry", "rz", "u3"]
