"""A transpiled circuit's cost on its device: gates, depth, and the time its reported durations imply.

Duration: ``QuantumCircuit.estimate_duration(target)``, the longest path through the transpiled
circuit with every instruction taking the device Target's duration for it on its qubits (rz is
virtual: 0), the final measurement included. A real shot also waits the device's repetition delay
(``default_rep_delay`` of its configuration, 250 µs on the current IBM devices) before the next
one, reported separately.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from qmacn_ros.quantum.devices.device import DeviceCircuit, two_qubit_gate

_NOT_GATES = ("measure", "delay", "barrier")


@dataclass(frozen=True)
class CircuitCost:
    """Cost of one execution (one shot) of a transpiled circuit."""

    device: str
    processor: str          # e.g. "Eagle r3"
    two_qubit_gate: str     # the native one ("ecr", "cz")
    qubits_used: int
    depth: int              # gate layers, measurement included
    two_qubit_depth: int    # layers of two-qubit gates
    two_qubit_gates: int
    one_qubit_pulses: int   # sx and x (physical pulses; rz is a frame change)
    virtual_rz: int
    duration_s: float       # critical path incl. the final measurement
    readout_s: float        # the longest measurement among the used qubits
    rep_delay_s: float      # the device's default wait between shots

    def as_dict(self) -> dict:
        return asdict(self)


def circuit_cost(dc: DeviceCircuit) -> CircuitCost:
    """The cost of ``dc``'s transpiled circuit on its device."""
    t, backend = dc.transpiled, dc.backend
    gates = [i for i in t.data if i.operation.name not in _NOT_GATES]
    two = sum(1 for i in gates if len(i.qubits) == 2)
    rz = sum(1 for i in gates if i.operation.name == "rz")
    conf = backend.configuration()
    proc = getattr(conf, "processor_type", None) or {}
    measure = backend.target["measure"]
    return CircuitCost(
        device=backend.name,
        processor=f"{proc.get('family', '?')} r{proc.get('revision', '?')}",
        two_qubit_gate=two_qubit_gate(backend),
        qubits_used=len(dc.qubits),
        depth=t.depth(lambda i: i.operation.name not in ("delay", "barrier")),
        two_qubit_depth=t.depth(lambda i: len(i.qubits) == 2 and i.operation.name not in _NOT_GATES),
        two_qubit_gates=two,
        one_qubit_pulses=sum(1 for i in gates if len(i.qubits) == 1) - rz,
        virtual_rz=rz,
        duration_s=float(t.estimate_duration(backend.target, unit="s")),
        readout_s=max(float(measure[(q,)].duration) for q in dc.qubits),
        rep_delay_s=float(getattr(conf, "default_rep_delay", 0.0) or 0.0),
    )


__all__ = ["CircuitCost", "circuit_cost"]
