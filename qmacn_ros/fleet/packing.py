"""A network's parameters as a packet and a validated packet back into a network (torch).

The packet, its layout and its validation are :mod:`qmacn_ros.interface.parameters`.
"""

from __future__ import annotations

import numpy as np
import torch

from qmacn_ros.interface.parameters import Layout, ParameterPacket, checksum


def layout_of(network: torch.nn.Module) -> Layout:
    """The layout of ``network``'s parameters (``named_parameters`` order = flat-vector order)."""
    named = list(network.named_parameters())
    layout = Layout(tuple(n for n, _ in named), tuple(tuple(int(d) for d in p.shape) for _, p in named))
    if layout.size != network.num_parameters():
        raise RuntimeError(f"layout size {layout.size} != num_parameters() {network.num_parameters()}")
    return layout


def pack(network: torch.nn.Module, uav_id: int, version: int, env_digest: str = "") -> ParameterPacket:
    """The packet of ``network``'s current parameters, made under the env section ``env_digest``."""
    values = network.get_flat_parameters().detach().cpu().numpy().astype(np.float32).reshape(-1)
    return ParameterPacket(
        version=int(version),
        uav_id=int(uav_id),
        architecture=network.architecture(),
        values=values,
        layout=layout_of(network),
        checksum=checksum(values),
        env_digest=str(env_digest),
    )


def apply(network: torch.nn.Module, values: np.ndarray) -> None:
    """Load validated flat ``values`` into ``network``."""
    network.set_flat_parameters(torch.as_tensor(np.asarray(values, dtype=np.float32)))
