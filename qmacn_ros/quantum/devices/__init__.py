"""The device layer: a network's circuit in Qiskit, on simulated devices (no rclpy, apart from the model).

The model (``qmacn_ros.quantum``) simulates its circuits itself; this package rebuilds the same circuits
gate for gate as Qiskit ``QuantumCircuit``s (``circuit.py``), states the engine's noise channels in
Qiskit Aer's terms (``engine_noise.py``), transpiles to an offline snapshot of a real IBM device
(qiskit-ibm-runtime's ``fake_provider``) and simulates it with that device's calibrated noise
(``device.py``), and estimates the network's observables on each of these backends in batches
(``estimators.py``). ``cost.py`` reports a circuit's cost on a device (gates, depth, duration).
docs/quantum.md "Devices (quantum/devices)".
"""

from qmacn_ros.quantum.devices.circuit import angle_table, network_circuit, z_expectations
from qmacn_ros.quantum.devices.device import DeviceCircuit, compile_for_device, fake_backend
from qmacn_ros.quantum.devices.engine_noise import engine_noise_circuit, readout_noise_model
from qmacn_ros.quantum.devices.estimators import AerDevice, EngineBackend, Estimator

__all__ = [
    "AerDevice",
    "DeviceCircuit",
    "EngineBackend",
    "Estimator",
    "angle_table",
    "compile_for_device",
    "engine_noise_circuit",
    "fake_backend",
    "network_circuit",
    "readout_noise_model",
    "z_expectations",
]
