"""The small, fast fleet profile of the pure fleet tests (no rclpy needed)."""

from __future__ import annotations

from pathlib import Path

import yaml

STEPS = 4
N_UAVS = 3
ROOT = Path(__file__).resolve().parents[1]


def write_small_profile(path: Path) -> Path:
    """3 UAVs, 8 users, 4 steps per episode, tiny QNNs, training from 4 transitions."""
    data = yaml.safe_load((ROOT / "config" / "default.yaml").read_text())
    data["env"]["world"].update(n_uavs=N_UAVS, n_users=8, episode_s=STEPS * 10.0, step_s=10.0)
    data["actor"].update(qubits=3, layers=1)
    data["critic"].update(qubits=2, layers=1)
    data["training"] = {**(data.get("training") or {}), "batch_size": 4, "learning_starts": 4,
                        "buffer_capacity": 100, "updates_per_episode": 1}
    path.write_text(yaml.safe_dump(data))
    return path
