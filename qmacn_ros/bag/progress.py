"""How far a recorder has written the fleet's states: the progress it reports to the sim (backpressure).

A state ``(episode, step)`` is on the ``UserStates`` topic once and on the ``UavState`` topic once per UAV.
The two are separate DDS readers, and the recorder's executor takes one message per reader per wait, so
with M UAVs the ``UavState`` reader can fall behind the ``UserStates`` one (measured at 16 UAVs: the
``UavState`` messages of step 6 were written when 25 steps of ``UserStates`` were, and the lag grew until
the writer's KEEP_LAST history overwrote states the recorder had not taken; docs/recording.md "Lossless
recording"). So a state counts as written only when its ``UserStates`` and all its ``UavState``
messages are. One writer delivers its samples in order, so the first ``UavState`` of a later state also
completes the one before (fewer than M of it may reach a recorder restarted in the middle of a state).
"""

from __future__ import annotations

State = tuple[int, int]  # (episode, step)


class StateProgress:
    """The last state written completely, from the ``(episode, step)`` of each message written."""

    def __init__(self, n_uavs: int, with_uav_states: bool = True) -> None:
        self.n_uavs = max(int(n_uavs), 1)
        self.with_uav_states = with_uav_states  # false: the recorder does not record UavState
        self._users: State | None = None
        self._uav_state: State | None = None  # the state of the last UavState written
        self._uav_count = 0  # how many of its UavState messages
        self._uav_complete: State | None = None

    def users(self, episode: int, step: int) -> None:
        """A ``UserStates`` of ``(episode, step)`` was written."""
        state = (int(episode), int(step))
        if self._users is None or state > self._users:
            self._users = state

    def uav_state(self, episode: int, step: int) -> None:
        """A ``UavState`` of ``(episode, step)`` was written."""
        state = (int(episode), int(step))
        if state != self._uav_state:
            done = self._uav_state
            if done is not None and (self._uav_complete is None or done > self._uav_complete):
                self._uav_complete = done
            self._uav_state, self._uav_count = state, 0
        self._uav_count += 1
        if self._uav_count >= self.n_uavs:
            self._uav_complete = state

    def written(self) -> State | None:
        """The last state whose ``UserStates`` and (if recorded) every ``UavState`` are written; None
        before the first."""
        if not self.with_uav_states or self._users is None:
            return self._users
        if self._uav_complete is None:
            return None
        return min(self._users, self._uav_complete)
