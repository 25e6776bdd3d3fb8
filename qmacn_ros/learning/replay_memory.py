"""What a replay buffer costs in memory, and the check that it fits before anything starts.

:class:`qmacn_ros.learning.replay.RunReplay` allocates its arrays with ``np.zeros``: the pages are taken
only as transitions arrive, so a buffer too large for the machine does not fail when it is made but
hours later, when it fills (or the kernel kills the process). A transition holds the state and the next
state (float32, ``state_dim`` each), every UAV's observation and next observation (float32, ``obs_dim``
each), every UAV's action (int64), the reward (float32) and the terminal flag (bool): at M = 64, N = 400
(state 2 M N = 51 200) a 50 000-transition buffer is about 20 GB. :func:`check_buffer_fits` refuses a
buffer whose full size exceeds the memory available (``MemAvailable`` of ``/proc/meminfo``) or a given
cap, with an error that names the field and the numbers.
"""

from __future__ import annotations

from pathlib import Path

from qmacn_ros.schema import ConfigError

FLOAT32, INT64, BOOL = 4, 8, 1
GIB = 1024 ** 3


def transition_bytes(state_dim: int, n_uavs: int, obs_dim: int) -> int:
    """Bytes of one stored transition (RunReplay's fields: state, observations, actions, reward,
    next_state, next_observations, terminal)."""
    return (2 * state_dim * FLOAT32 + 2 * n_uavs * obs_dim * FLOAT32 + n_uavs * INT64 + FLOAT32 + BOOL)


def buffer_bytes(capacity: int, state_dim: int, n_uavs: int, obs_dim: int, runs: int = 1) -> int:
    """Bytes of ``runs`` full buffers of ``capacity`` transitions."""
    return int(runs) * int(capacity) * transition_bytes(state_dim, n_uavs, obs_dim)


def available_bytes(meminfo: str | Path = "/proc/meminfo") -> int | None:
    """The memory the kernel estimates is available for new allocations (``MemAvailable``), or None."""
    try:
        for line in Path(meminfo).read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def capacity_for_run(capacity: int, training_episodes: int, steps_per_episode: int) -> int:
    """The transitions a buffer needs: ``capacity`` (the profile's |D|), or fewer where a run of
    ``training_episodes`` episodes of ``steps_per_episode`` steps produces fewer (at least 1; a negative
    ``training_episodes``, unknown, keeps ``capacity``). An inference-only fleet (0 training episodes)
    then holds no full-size buffer it never fills."""
    if training_episodes < 0:
        return int(capacity)
    return max(1, min(int(capacity), int(training_episodes) * int(steps_per_episode)))


def check_buffer_fits(capacity: int, state_dim: int, n_uavs: int, obs_dim: int, runs: int = 1,
                      limit_bytes: int | None = None) -> int:
    """The full buffers' bytes; a ConfigError on ``training.buffer_capacity`` if they exceed
    ``limit_bytes`` (None: :func:`available_bytes`; no check where that is unknown)."""
    need = buffer_bytes(capacity, state_dim, n_uavs, obs_dim, runs)
    source = "the given limit"
    if limit_bytes is None:
        limit_bytes, source = available_bytes(), "the memory available (MemAvailable)"
    if limit_bytes is not None and need > limit_bytes:
        each = transition_bytes(state_dim, n_uavs, obs_dim)
        raise ConfigError("training.buffer_capacity", (
            f"{runs} x {capacity} transitions of {each} bytes (state {state_dim} and next state float32, "
            f"{n_uavs} observations of {obs_dim} and next ones, actions, reward, flag) need "
            f"{need / GIB:.2f} GiB, more than {source}, {limit_bytes / GIB:.2f} GiB: lower "
            f"buffer_capacity (at most {limit_bytes // (each * runs)}) or the state size "
            "(fewer UAVs or users, or critic_input: uav_summary)"))
    return need
