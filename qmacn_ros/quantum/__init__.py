"""Simulated quantum neural networks (torch, no rclpy): statevector engine, actor/critic, QASM."""

from qmacn_ros.quantum.config import QNNConfig
from qmacn_ros.quantum.networks import QuantumActor, QuantumCritic

__all__ = ["QNNConfig", "QuantumActor", "QuantumCritic"]
