"""QuantumActor and QuantumCritic (Eqs. obs:actor, obs:critic) as torch modules."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import torch
from torch import Tensor, nn

from qmacn_ros.quantum import engine
from qmacn_ros.quantum import shots as shot_sampling
from qmacn_ros.quantum.circuit import Ansatz, observable_name, reference_probabilities
from qmacn_ros.quantum.config import QNNConfig
from qmacn_ros.quantum.fast import FastForward, softmax
from qmacn_ros.quantum.fused import FusedCircuit
from qmacn_ros.quantum.fused_shift import fused_shift_grad
from qmacn_ros.quantum.native import uses_native
from qmacn_ros.quantum.native.circuit import NativeCircuit
from qmacn_ros.quantum.param_shift import ParameterShift, ShiftPlan, parameter_shift_grad
from qmacn_ros.quantum.readout import flip_bits

#: Largest qubit count simulated with fused block matrices (their size grows as 4^q).
FUSED_MAX_QUBITS = 8
#: Fewest blocks for which the fused engine uses its hand-written backward (fused_adjoint.py): it saves
#: per block, but costs a little more per call, so below this the plain-autograd path is as fast or
#: faster (bench/qnn_throughput.py, B = 32: 6-block actor 2.9 vs 2.6 ms, 50-block critic 4.6 vs 5.5 ms).
ADJOINT_MIN_BLOCKS = 12


def native_circuit(config: QNNConfig, ansatz: Ansatz, dtype: torch.dtype) -> NativeCircuit | None:
    """The native kernel for ``ansatz`` where ``config`` runs on it here (:func:`uses_native`)."""
    return NativeCircuit(ansatz, dtype) if uses_native(config) else None


def detach_prepared(prepared: Tensor | tuple[Tensor, ...]) -> Tensor | tuple[Tensor, ...]:
    """A simulator's prepared weights (one tensor or a tuple) without their autograd graph."""
    return tuple(t.detach() for t in prepared) if isinstance(prepared, tuple) else prepared.detach()


#: Upper bound on simulated entries per chunk of shifted circuits (gate-by-gate parameter shift).
_SHIFT_CHUNK_ELEMENTS = 1 << 22


class QuantumNetwork(nn.Module):
    """Data re-uploading circuit with Pauli-Z-product readout scaled by beta (docs/quantum.md)."""

    kind = "quantum"

    def __init__(self, config: QNNConfig, input_dim: int, n_outputs: int) -> None:
        super().__init__()
        if not isinstance(config, QNNConfig):
            raise TypeError(f"config must be a QNNConfig, got {type(config).__name__}")
        for name, value in (("input_dim", input_dim), ("n_outputs", n_outputs)):
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        self.config = config
        self.input_dim = input_dim
        self.ansatz = Ansatz.from_config(config, input_dim, n_outputs)
        self.complex_dtype = torch.complex128 if config.precision == "complex128" else torch.complex64
        self.real_dtype = torch.float64 if config.precision == "complex128" else torch.float32
        self.dim = 2**config.qubits
        self.table = engine.z_product_table(config.qubits, list(self.ansatz.observables), self.real_dtype)
        #: fused blocks (2^q x 2^q matrices) up to FUSED_MAX_QUBITS, gate by gate (None) above
        fused = config.qubits <= FUSED_MAX_QUBITS
        adjoint = self.ansatz.blocks >= ADJOINT_MIN_BLOCKS
        self.fused = FusedCircuit(self.ansatz, self.complex_dtype, adjoint) if fused else None
        self.native = native_circuit(config, self.ansatz, self.complex_dtype)
        init = torch.empty(self.ansatz.weight_shape).uniform_(-config.init_scale, config.init_scale)
        self.weights = nn.Parameter(init)
        self._plan: ShiftPlan | None = None
        self._caches: dict[str, tuple[tuple[int, int], object]] = {}
        self._fast_key: tuple[int, int] | None = None
        self._fast: FastForward | None = None
        #: the RNG of the shot sampling (``shots`` > 0); None: torch's global RNG (offline training)
        self.shot_generator: torch.Generator | None = None

    # --- simulation -------------------------------------------------------------------------------
    @property
    def simulator(self) -> NativeCircuit | FusedCircuit | None:
        """The noise-free engine of batched calls: the native kernel where enabled, else the fused one."""
        return self.native if self.native is not None else self.fused

    def _probabilities(self, weights: Tensor, angles: Tensor) -> Tensor:
        sim = self.simulator
        if self.config.noisy or sim is None:
            noise = (self.config.depolarizing, self.config.amplitude_damping)
            return reference_probabilities(self.ansatz, weights, angles, self.complex_dtype, noise)
        if weights is not self.weights:
            return sim.probabilities(weights, angles)
        if torch.is_grad_enabled() and weights.requires_grad:
            # differentiable build; its detached copy serves later no-grad calls with these weights
            # (e.g. V(s') right after V(s) in a TD update)
            prepared = sim.prepare(weights)
            self._caches["simulator"] = (self._weights_key(), detach_prepared(prepared))
        else:
            prepared = self._inference_prepared()
        return sim.probabilities(weights, angles, prepared)

    def _weights_key(self) -> tuple[int, int]:
        """Changes whenever the weights do (in-place updates bump ``_version``)."""
        return (self.weights._version, self.weights.data_ptr())

    def _cached(self, name: str, build: Callable[[Tensor], object]) -> object:
        """``build(weights)`` without autograd, cached under ``name`` while the weights do not change."""
        key = self._weights_key()
        hit = self._caches.get(name)
        if hit is not None and hit[0] == key:
            return hit[1]
        with torch.no_grad():
            value = build(self.weights.detach())
        self._caches[name] = (key, value)
        return value

    def _inference_prepared(self) -> Tensor | tuple[Tensor, Tensor]:
        """The simulator's prepared weights (block matrices or gate matrices), cached."""
        return self._cached("simulator", self.simulator.prepare)

    def _inference_matrices(self) -> Tensor:
        """The fused block matrices of the current weights (for the numpy fast path), cached (one cache
        with the simulator's when that is the fused engine)."""
        if self.simulator is self.fused:
            return self._inference_prepared()
        return self._cached("fused", self.fused.block_matrices)

    def _measure(self, probs: Tensor) -> Tensor:
        """Exact expectations, or shot estimates when ``shots`` > 0 (straight-through gradient); with
        ``readout_error`` > 0 of the outcomes after the bit flips."""
        if self.config.readout_error > 0:
            probs = flip_bits(probs, self.config.readout_error, self.config.qubits)
        exact = probs @ self.table.to(probs.dtype)
        if self.config.shots == 0:
            return exact
        estimate = shot_sampling.estimate(probs, self.table, self.config.shots, self.shot_generator)
        return exact + (estimate - exact).detach()

    def _evaluate(self, weights: Tensor, angles: Tensor) -> Tensor:
        return self._measure(self._probabilities(weights, angles))

    def _shift_gradient(self, weights: Tensor, angles: Tensor, grad_out: Tensor) -> Tensor:
        """Backward of the parameter-shift mode (Eq. param-shift; rules in param_shift.py)."""
        if self._plan is None:
            self._plan = ShiftPlan(self.ansatz)
        if self.fused is not None and not self.config.noisy and self.config.readout_error == 0:
            return fused_shift_grad(self.fused, self._plan, weights, angles, grad_out, self.config.shots)
        d = self.dim
        per_set = angles.shape[0] * (d * d if self.config.noisy else d) * 4  # one shifted set's states
        chunk = max(1, _SHIFT_CHUNK_ELEMENTS // per_set)
        return parameter_shift_grad(weights, angles, grad_out, self._evaluate, self._plan, chunk)

    def expectations(self, x: Tensor) -> Tensor:
        """<O_i> (B, n_outputs) in [-1, 1] for inputs (B, input_dim) (or (input_dim,) -> (n_outputs,))."""
        x, single = self._check_input(x)
        angles = self.ansatz.chunked_angles(x, self.config.input_scale).to(self.real_dtype)
        training = torch.is_grad_enabled() and self.weights.requires_grad
        if self.config.gradient == "parameter_shift" and training:
            values = ParameterShift.apply(self.weights, angles, self._evaluate, self._shift_gradient)
        else:
            values = self._evaluate(self.weights, angles)
        values = values.to(torch.float32)
        return values[0] if single else values

    @property
    def fast_inference(self) -> bool:
        """Whether :meth:`expectations_numpy` runs in numpy (noise-free, exact, fused circuits)."""
        c = self.config
        return self.fused is not None and not c.noisy and c.shots == 0 and c.readout_error == 0

    def expectations_numpy(self, x: np.ndarray | Sequence[float]) -> np.ndarray:
        """<O_i> (n_outputs,) for one input (input_dim,), without autograd (inference only).

        With :attr:`fast_inference`, computed in numpy over the cached block matrices
        (``qmacn_ros.quantum.fast``; equal to :meth:`expectations` up to float rounding); otherwise by
        :meth:`expectations` (noise, shots and unfused circuits). float32, like :meth:`expectations`.
        """
        x = np.asarray(x, dtype=np.float32)
        if x.shape != (self.input_dim,):
            raise ValueError(f"{self.kind} expects one input of shape ({self.input_dim},), got {x.shape}")
        if not self.fast_inference:
            with torch.inference_mode():
                return self.expectations(torch.tensor(x)).numpy()
        if not np.isfinite(x).all():
            raise ValueError(f"{self.kind} input contains NaN or infinite values")
        key = self._weights_key()
        if self._fast is None or self._fast_key != key:
            with torch.no_grad():
                matrices = self._inference_matrices()
            signs = engine.z_signs(self.config.qubits)
            self._fast = FastForward(self.ansatz, self.config.input_scale, signs, self.table, matrices)
            self._fast_key = key
        return self._fast.expectations(x).astype(np.float32, copy=False)

    def _check_input(self, x: Tensor) -> tuple[Tensor, bool]:
        if not isinstance(x, Tensor):
            x = torch.as_tensor(np.asarray(x, dtype=np.float32))
        single = x.dim() == 1
        if single:
            x = x.unsqueeze(0)
        if x.dim() != 2 or x.shape[1] != self.input_dim:
            raise ValueError(
                f"{self.kind} expects inputs of shape (B, {self.input_dim}), got {tuple(x.shape)}"
            )
        if not torch.isfinite(x).all():
            raise ValueError(f"{self.kind} input contains NaN or infinite values")
        return x, single

    # --- parameters -------------------------------------------------------------------------------
    def num_parameters(self) -> int:
        """Number of trainable angles."""
        return self.weights.numel()

    def get_flat_parameters(self) -> Tensor:
        """A float32 copy of all trainable angles (the order of ``weights.flatten()``)."""
        return self.weights.detach().reshape(-1).to(torch.float32).clone()

    def set_flat_parameters(self, values: Tensor | Sequence[float] | np.ndarray) -> None:
        """Overwrite all trainable angles from a flat vector of length :meth:`num_parameters`."""
        v = torch.as_tensor(np.asarray(values.detach().cpu() if isinstance(values, Tensor) else values))
        if v.dim() != 1 or v.numel() != self.num_parameters():
            raise ValueError(
                f"{self.architecture()}: expected a flat parameter vector of length "
                f"{self.num_parameters()}, got shape {tuple(v.shape)}"
            )
        if not v.is_floating_point() and v.dtype not in (torch.int32, torch.int64):
            raise ValueError(f"parameter vector must be numeric, got {v.dtype}")
        v = v.to(torch.float32)
        if not torch.isfinite(v).all():
            raise ValueError(f"{self.architecture()}: parameter vector contains NaN or infinite values")
        with torch.no_grad():
            self.weights.copy_(v.reshape(self.weights.shape))

    def observable_names(self) -> list[str]:
        """Names of the measured observables, e.g. ['Z0', 'Z1', 'Z2', 'Z3', 'Z0Z1']."""
        return [observable_name(w) for w in self.ansatz.observables]

    def architecture(self) -> str:
        """Identifies the circuit shape, e.g. 'quantum-actor:qubits=4,layers=3,in=7,out=5,...'."""
        a = self.ansatz
        return (
            f"quantum-{self.kind}:qubits={a.qubits},layers={a.layers},in={a.input_dim},"
            f"out={len(a.observables)},encoding={a.encoding},entangler={a.entangler}"
        )

    def extra_repr(self) -> str:
        return f"{self.architecture()}, parameters={self.num_parameters()}"


class QuantumActor(QuantumNetwork):
    """Quantum actor: logits beta_a * <O_a>_{o,theta} (Eq. obs:actor); softmax is the caller's."""

    kind = "actor"

    def __init__(self, config: QNNConfig, input_dim: int, n_actions: int) -> None:
        super().__init__(config, input_dim, n_actions)
        self.n_actions = n_actions

    def forward(self, x: Tensor) -> Tensor:
        """Logits (B, n_actions) for observations (B, input_dim)."""
        return self.readout(self.expectations(x))

    def readout(self, expectations: Tensor) -> Tensor:
        """Logits beta_a * <O_a> from expectations (..., n_actions) (Eq. obs:actor)."""
        return self.config.beta * expectations

    def action_probabilities(self, x: np.ndarray | Sequence[float]) -> np.ndarray:
        """pi_theta(. | o) = softmax(logits) (n_actions,) float64 for one observation (inference only).

        The fast numpy path of :meth:`expectations_numpy` where it applies; otherwise exactly the torch
        forward and softmax (float32, as ``torch.softmax(actor(x))``).
        """
        if self.fast_inference:
            return softmax(self.config.beta * self.expectations_numpy(x))  # pi_theta_m = softmax, section 5-B
        x = np.asarray(x, dtype=np.float32)
        if x.shape != (self.input_dim,):
            raise ValueError(f"{self.kind} expects one input of shape ({self.input_dim},), got {x.shape}")
        with torch.inference_mode():
            return torch.softmax(self(torch.tensor(x).reshape(1, -1)), dim=-1).double().numpy()[0]


class QuantumCritic(QuantumNetwork):
    """Quantum centralized critic: V(s) = beta_c * <O_c>_{s,phi} with O_c = Z_0 (Eq. obs:critic)."""

    kind = "critic"

    def __init__(self, config: QNNConfig, input_dim: int) -> None:
        super().__init__(config, input_dim, 1)

    def forward(self, x: Tensor) -> Tensor:
        """Values (B,) for global states (B, input_dim)."""
        return self.readout(self.expectations(x))

    def readout(self, expectations: Tensor) -> Tensor:
        """Values beta_c * <Z_0> from expectations (..., 1) (Eq. obs:critic)."""
        return self.config.beta * expectations[..., 0]


__all__ = ["QuantumActor", "QuantumCritic", "QuantumNetwork"]
