"""A circuit on an offline snapshot of a real IBM device (qiskit-ibm-runtime's ``fake_provider``).

:func:`compile_for_device` transpiles to the device's native gates and coupling map (Qiskit's preset
pass manager), optionally schedules it ALAP (the idle periods become ``delay``s), and keeps the
result twice: as transpiled on all of the device's qubits (for its cost) and compacted to the
physical qubits it uses, with the device's calibrated noise for those qubits only, which Aer simulates
in milliseconds instead of processing the whole device's noise model (seconds) per call. The noise is
what ``qiskit_aer.noise.NoiseModel.from_backend`` builds, per used qubit and gate: the reported gate
error as depolarizing on top of thermal relaxation over the gate's duration (T1, T2), the reported
readout error, and, with ``idle_noise``, thermal relaxation during every scheduled delay.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

from qiskit import QuantumCircuit, transpile
from qiskit.circuit import Delay
from qiskit.providers import BackendV2
from qiskit.transpiler import PassManager
from qiskit_aer.noise import NoiseModel, RelaxationNoisePass
from qiskit_aer.noise.device.models import basic_device_gate_errors, basic_device_readout_errors
from qiskit_ibm_runtime import fake_provider


def device_names() -> list[str]:
    """Names of the offline devices, e.g. 'fake_sherbrooke' (every ``Fake*`` backend that has a device)."""
    names = []
    for attr in dir(fake_provider):
        if attr.startswith("Fake") and not attr.startswith(("FakeProvider", "FakeFractional")):
            names.append("fake_" + attr[4:].removesuffix("V2").lower())
    return sorted(names)


@cache
def fake_backend(name: str) -> BackendV2:
    """The offline device ``name`` ('fake_sherbrooke' or 'sherbrooke'); ValueError listing the known ones."""
    key = name.lower().removeprefix("fake_")
    for attr in dir(fake_provider):
        if attr.startswith("Fake") and attr[4:].removesuffix("V2").lower() == key:
            return getattr(fake_provider, attr)()
    raise ValueError(f"unknown device {name!r}; known: {', '.join(device_names())}")


def two_qubit_gate(backend: BackendV2) -> str:
    """The device's native two-qubit gate ('ecr' on Eagle, 'cz' on Heron, ...)."""
    names = [n for n in backend.target.operation_names
             if backend.target.operation_from_name(n).num_qubits == 2 and n != "delay"]
    if not names:
        raise ValueError(f"{backend.name} has no two-qubit gate")
    return sorted(names)[0]


@dataclass(frozen=True)
class DeviceCircuit:
    """A circuit compiled for a device: the transpiled circuit, its compact form and that form's noise."""

    backend: BackendV2
    transpiled: QuantumCircuit  # on all of the device's qubits (cost, duration)
    compact: QuantumCircuit     # on the used physical qubits only, in the order of ``qubits``
    qubits: tuple[int, ...]     # the physical qubits used
    noise_model: NoiseModel     # the device's noise on ``qubits`` (compact indices)


def used_qubits(circuit: QuantumCircuit) -> tuple[int, ...]:
    """Physical qubits on which the circuit does anything but wait."""
    return tuple(sorted({circuit.find_bit(q).index for inst in circuit.data
                         if inst.operation.name not in ("delay", "barrier") for q in inst.qubits}))


def compact_circuit(circuit: QuantumCircuit, qubits: tuple[int, ...]) -> QuantumCircuit:
    """``circuit`` on ``qubits`` only (renumbered 0..k-1); the other qubits hold only delays."""
    index = {p: i for i, p in enumerate(qubits)}
    out = QuantumCircuit(len(qubits), circuit.num_clbits, name=circuit.name)
    for inst in circuit.data:
        qs = [circuit.find_bit(q).index for q in inst.qubits]
        if all(q in index for q in qs):
            clbits = [circuit.find_bit(c).index for c in inst.clbits]
            out.append(inst.operation, [index[q] for q in qs], clbits)
    return out


@cache
def _device_errors(name: str) -> tuple[list, list]:
    """Aer's readout and gate errors of every qubit of device ``name`` (seconds to compute: once)."""
    target = fake_backend(name).target
    return basic_device_readout_errors(target=target), basic_device_gate_errors(target=target)


def device_noise_model(backend: BackendV2, qubits: tuple[int, ...]) -> NoiseModel:
    """``NoiseModel.from_backend``'s gate and readout errors of ``qubits``, renumbered 0..k-1."""
    index = {p: i for i, p in enumerate(qubits)}
    model = NoiseModel(basis_gates=list(backend.target.operation_names))
    readout, gates = _device_errors(backend.name)
    for qs, error in readout:
        if all(q in index for q in qs):
            model.add_readout_error(error, [index[q] for q in qs])
    for name, qs, error in gates:
        if all(q in index for q in qs):
            model.add_quantum_error(error, name, [index[q] for q in qs])
    return model


def idle_relaxation(backend: BackendV2, qubits: tuple[int, ...]) -> RelaxationNoisePass:
    """Thermal relaxation during delays on ``qubits`` (T2 capped at 2 T1, as ``from_backend`` does)."""
    props = [backend.target.qubit_properties[q] for q in qubits]
    return RelaxationNoisePass(t1s=[p.t1 for p in props], t2s=[min(p.t2, 2 * p.t1) for p in props],
                               dt=backend.dt, op_types=Delay)


def compile_for_device(circuit: QuantumCircuit, backend: BackendV2, optimization_level: int = 3,
                       seed: int = 0, idle_noise: bool = True, noise: bool = True) -> DeviceCircuit:
    """Transpile ``circuit`` (parametric or bound) for ``backend`` and prepare its noisy simulation
    (``noise`` False: an empty noise model, for the cost alone)."""
    transpiled = transpile(circuit, backend=backend, optimization_level=optimization_level,
                           seed_transpiler=seed, scheduling_method="alap" if idle_noise else None)
    qubits = used_qubits(transpiled)
    compact = compact_circuit(transpiled, qubits)
    if idle_noise:
        compact = PassManager([idle_relaxation(backend, qubits)]).run(compact)
    model = device_noise_model(backend, qubits) if noise else NoiseModel()
    return DeviceCircuit(backend, transpiled, compact, qubits, model)


__all__ = ["DeviceCircuit", "compact_circuit", "compile_for_device", "device_names", "device_noise_model",
           "fake_backend", "two_qubit_gate", "used_qubits"]
