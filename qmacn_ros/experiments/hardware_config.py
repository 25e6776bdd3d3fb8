"""The ``qmacn-hardware`` study's configuration (config/hardware.yaml): sections ``eval`` and ``cost``."""

from __future__ import annotations

from dataclasses import dataclass, field

from qmacn_ros.schema import ConfigError, bounded


def _check_devices(devices: tuple[str, ...], key: str) -> None:
    from qmacn_ros.quantum.devices.device import device_names

    known = device_names()
    for i, name in enumerate(devices):
        if ("fake_" + name.lower().removeprefix("fake_")) not in known:
            raise ConfigError(f"{key}[{i}]", f"unknown device {name!r}; known: {', '.join(known)}")


@dataclass(frozen=True)
class HardwareEvalConfig:
    """Greedy episodes of trained policies with the actors' <O> taken from each backend (docs/quantum.md)."""

    #: policy files (policies/*.pt), checkpoints (final.pt beside a summary.json) or run folders
    policies: tuple[str, ...] = ("policies/qmacn_default.pt",)
    episodes: int = bounded(100, ge=1, doc="greedy episodes per policy and backend (seeds as offline eval)")
    batch: int = bounded(100, ge=1, doc="episodes side by side (one Aer call per actor and step)")
    shots: int = bounded(1024, ge=1, doc="shots per circuit execution of the shot-based backends")
    shots_sweep: tuple[int, ...] = bounded((), ge=1, doc="more shot counts S, each an exact-circuit backend "
                                                          "(the finite-shot study, issue 28 item 2)")
    depolarizing: tuple[float, ...] = bounded((1e-3, 3e-3, 1e-2, 3e-2), gt=0.0, le=0.75)
    amplitude_damping: tuple[float, ...] = bounded((), gt=0.0, le=1.0)
    readout_error: tuple[float, ...] = bounded((1e-2, 3e-2), gt=0.0, le=0.5)
    devices: tuple[str, ...] = ("fake_sherbrooke", "fake_fez")
    idle_noise: bool = True
    optimization_level: int = bounded(3, ge=0, le=3, doc="Qiskit transpiler preset level")
    seed: int = bounded(0, ge=0, doc="transpiler and Aer sampling seed (episodes: each policy's own seed)")

    def __post_init__(self) -> None:
        if not self.policies:
            raise ConfigError("policies", "name at least one policy file, checkpoint or run folder")
        _check_devices(self.devices, "devices")


@dataclass(frozen=True)
class HardwareCostConfig:
    """Circuit executions, shots, gates and device time per decision and per training update."""

    #: the profiles whose networks are costed (each one's actor and critic), in the tables' order
    profiles: tuple[str, ...] = ("config/default.yaml",)
    devices: tuple[str, ...] = ("fake_sherbrooke", "fake_fez")
    shots: int = bounded(1024, ge=1, doc="shots per circuit execution")
    optimization_level: int = bounded(3, ge=0, le=3, doc="Qiskit transpiler preset level")
    seed: int = bounded(0, ge=0, doc="transpiler seed and the networks' random weights")

    def __post_init__(self) -> None:
        if not self.profiles:
            raise ConfigError("profiles", "name at least one profile (config/default.yaml)")
        _check_devices(self.devices, "devices")


@dataclass(frozen=True)
class HardwareConfig:
    """config/hardware.yaml."""

    eval: HardwareEvalConfig = field(default_factory=HardwareEvalConfig)
    cost: HardwareCostConfig = field(default_factory=HardwareCostConfig)


__all__ = ["HardwareConfig", "HardwareCostConfig", "HardwareEvalConfig"]
