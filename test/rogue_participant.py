"""A rogue participant on the fleet's ROS domain, without the fleet's keys (not a test module itself).

Used in-process by test_fleet_auth_nodes.py and as a process beside ``scripts/fleet.sh`` by
test_fleet_auth_script.py (``python test/rogue_participant.py N_UAVS OUT.json``: runs until SIGINT or
SIGTERM, then writes what it sent). It republishes every genuine actor-parameter packet with altered
values, a recomputed CRC-32 and a much higher version (keeping the learner's signature, or signing with
a key of its own), answers every observation with moves of its own (unsigned, or with the sim's tag of
the observation), injects observations of later steps and experiences, and claims for every agent and
the learner a far newer parameter version in their status messages.
"""

from __future__ import annotations

import array
import json
import sys

import numpy as np
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey
from qmacn_msgs.msg import ActorParameters, Experience, Move, Observation
from std_msgs.msg import UInt64MultiArray

from qmacn_ros.fleet import signing
from qmacn_ros.interface import parameters
from qmacn_ros.nodes import qos

ROGUE_VERSION = 1000  # added to every genuine version it sees
ROGUE_MARK = bytes(48)  # the stamp and tag of the rogue's own observations (so it does not answer itself)


class Rogue:
    """A participant without the fleet's keys, doing what it can on every control topic."""

    def __init__(self, node, n_uavs: int):
        self.node = node
        self.own_key = Ed25519PrivateKey.generate()
        self.sent = {"parameters": 0, "moves": 0, "observations": 0, "experiences": 0, "statuses": 0}
        self.param_pub = node.create_publisher(ActorParameters, qos.ACTOR_PARAMETERS,
                                               qos.actor_parameters_qos(n_uavs))
        self.move_pubs = [node.create_publisher(Move, qos.move_topic(m), qos.move_qos())
                          for m in range(n_uavs)]
        self.obs_pubs = [node.create_publisher(Observation, qos.observation_topic(m), qos.observation_qos())
                         for m in range(n_uavs)]
        self.exp_pub = node.create_publisher(Experience, qos.EXPERIENCE, qos.experience_qos())
        node.create_subscription(ActorParameters, qos.ACTOR_PARAMETERS, self._on_parameters,
                                 qos.actor_parameters_qos(n_uavs))
        for m in range(n_uavs):
            node.create_subscription(Observation, qos.observation_topic(m), self._on_observation,
                                     qos.observation_qos())
        node.create_subscription(Experience, qos.EXPERIENCE, self._on_experience, qos.experience_qos())
        self.status_pubs = [node.create_publisher(UInt64MultiArray, qos.agent_status_topic(m),
                                                  qos.status_qos()) for m in range(n_uavs)]
        self.learner_status_pub = node.create_publisher(UInt64MultiArray, qos.LEARNER_STATUS,
                                                        qos.status_qos())

    def claim_versions(self, version: int) -> None:
        """Every agent and the learner 'run' ``version`` (an agent's status: [boot_id, version])."""
        for pub in self.status_pubs:
            pub.publish(UInt64MultiArray(data=[1, version] + [0] * 8))
            self.sent["statuses"] += 1
        self.learner_status_pub.publish(UInt64MultiArray(data=[1, 99, version]))
        self.sent["statuses"] += 1

    def _on_parameters(self, msg):
        if msg.version >= ROGUE_VERSION:
            return  # its own
        values = np.frombuffer(msg.values, dtype=np.float32) + np.float32(0.7)
        for own_signature in (False, True):
            forged = ActorParameters(
                header=msg.header, version=msg.version + ROGUE_VERSION + int(own_signature),
                uav_id=msg.uav_id, architecture=msg.architecture, values=array.array("f", values.tobytes()),
                names=list(msg.names),
                ranks=msg.ranks, shape_dims=msg.shape_dims, checksum=parameters.checksum(values),
                env_digest=msg.env_digest, signature=msg.signature)  # the digest is no secret
            if own_signature:
                fresh = bytes(msg.signature)[:16]  # the genuine stamp (run, learner's boot)
                forged.signature = fresh + self.own_key.sign(signing.parameters_bytes(forged, fresh))
            self.param_pub.publish(forged)
            self.sent["parameters"] += 1

    def _on_observation(self, msg):
        if bytes(msg.signature) == ROGUE_MARK:
            return
        m = msg.uav_id
        for signature in (b"", bytes(msg.signature)):  # unsigned, and with the sim's tag of the observation
            self.move_pubs[m].publish(Move(episode=msg.episode, step=msg.step, uav_id=m,
                                           action=1 + (msg.step + m) % 4, policy_version=7,
                                           action_probabilities=array.array("f", [0.2] * 5),
                                           signature=signature))
            self.sent["moves"] += 1
        # an observation of a later step: an agent that took it would skip the real ones as stale
        self.obs_pubs[m].publish(Observation(episode=msg.episode, step=msg.step + 2, uav_id=m,
                                             values=msg.values, alive=True, explore=True, epsilon=1.0,
                                             env_digest=msg.env_digest, signature=ROGUE_MARK))
        self.sent["observations"] += 1

    def _on_experience(self, msg):
        if msg.reward == 99.0:
            return
        if msg.terminated or msg.truncated:
            self.claim_versions(ROGUE_VERSION + msg.episode)
        self.exp_pub.publish(Experience(episode=msg.episode, step=msg.step + 1, num_uavs=msg.num_uavs,
                                        obs_dim=msg.obs_dim, state=msg.state, observations=msg.observations,
                                        actions=msg.actions, reward=99.0, next_state=msg.next_state,
                                        next_observations=msg.next_observations,
                                        truncated=msg.truncated, terminated=msg.terminated,
                                        env_digest=msg.env_digest,
                                        signature=msg.signature))
        self.sent["experiences"] += 1


class Replayer:
    """A participant without keys that records the fleet's genuine signed messages and plays them back.

    In this run: each UAV's first observation of episode 0 again at the start of every later episode
    (and each agent's move of the step before, with every observation), all of episode 0's experiences
    after every later training episode, and the first (version 0) status of every agent and of the
    learner with every episode end. With ``earlier`` (the ``captured`` of a Replayer of an earlier run on
    the same keys): that run's observations, moves and experiences of the same (episode, step), and its
    statuses. Always: a forged recorder status (unsigned) claiming no progress, with every episode end.
    ``replay=False`` only records (the clean run whose messages a later run gets replayed).
    """

    def __init__(self, node, n_uavs: int, earlier: dict | None = None, replay: bool = True):
        self.node, self.n_uavs, self.earlier, self.replay = node, n_uavs, earlier, replay
        self.captured: dict = {"observation": {}, "move": {}, "experience": {}, "agent_status": {},
                               "learner_status": []}
        self.sent = {"observations": 0, "moves": 0, "experiences": 0, "statuses": 0, "earlier": 0,
                     "recorder_statuses": 0}
        self._seen: set[bytes] = set()  # signatures captured: its own replays are not captured again
        for kind in ("observation", "move", "experience") if earlier is not None else ():
            self._seen.update(bytes(msg.signature) for msg in earlier[kind].values())
        for statuses in ([*earlier["agent_status"].values(), earlier["learner_status"]]
                         if earlier is not None else []):
            self._seen.update(bytes(array.array("Q", msg.data)) for msg in statuses)
        self.obs_pubs = [node.create_publisher(Observation, qos.observation_topic(m), qos.observation_qos())
                         for m in range(n_uavs)]
        self.move_pubs = [node.create_publisher(Move, qos.move_topic(m), qos.move_qos())
                          for m in range(n_uavs)]
        self.exp_pub = node.create_publisher(Experience, qos.EXPERIENCE, qos.experience_qos())
        self.status_pubs = [node.create_publisher(UInt64MultiArray, qos.agent_status_topic(m),
                                                  qos.status_qos()) for m in range(n_uavs)]
        self.learner_status_pub = node.create_publisher(UInt64MultiArray, qos.LEARNER_STATUS,
                                                        qos.status_qos())
        self.recorder_status_pub = node.create_publisher(UInt64MultiArray, qos.RECORDER_STATUS,
                                                         qos.status_qos())
        for m in range(n_uavs):
            node.create_subscription(Observation, qos.observation_topic(m), self._on_observation,
                                     qos.observation_qos())
            node.create_subscription(Move, qos.move_topic(m), self._on_move, qos.move_qos())
            node.create_subscription(UInt64MultiArray, qos.agent_status_topic(m),
                                     lambda msg, m=m: self._on_status(("agent", m), msg), qos.status_qos())
        node.create_subscription(Experience, qos.EXPERIENCE, self._on_experience, qos.experience_qos())
        node.create_subscription(UInt64MultiArray, qos.LEARNER_STATUS,
                                 lambda msg: self._on_status(("learner", -1), msg), qos.status_qos())

    def _new(self, msg) -> bool:
        sig = bytes(msg.signature) if hasattr(msg, "signature") else bytes(array.array("Q", msg.data))
        if sig in self._seen:
            return False
        self._seen.add(sig)
        return True

    def _on_status(self, who, msg):
        if not self._new(msg):
            return
        if who[0] == "agent":
            self.captured["agent_status"].setdefault(who[1], []).append(msg)
        else:
            self.captured["learner_status"].append(msg)

    def _on_observation(self, msg):
        if not self._new(msg):
            return
        key = (msg.episode, msg.step, msg.uav_id)
        self.captured["observation"][key] = msg
        if not self.replay:
            return
        m = msg.uav_id
        if msg.step == 0 and msg.episode >= 1 and (0, 0, m) in self.captured["observation"]:
            self.obs_pubs[m].publish(self.captured["observation"][(0, 0, m)])  # this run's, again
            self.sent["observations"] += 1
        before = self.captured["move"].get((msg.episode, msg.step - 1, m))
        if before is not None:
            self.move_pubs[m].publish(before)
            self.sent["moves"] += 1
        if self.earlier is not None:
            for kind, pubs in (("observation", self.obs_pubs), ("move", self.move_pubs)):
                old = self.earlier[kind].get(key)
                if old is not None:
                    pubs[m].publish(old)
                    self.sent["earlier"] += 1

    def _on_move(self, msg):
        if self._new(msg):
            self.captured["move"][(msg.episode, msg.step, msg.uav_id)] = msg

    def _on_experience(self, msg):
        if not self._new(msg):
            return
        self.captured["experience"][(msg.episode, msg.step)] = msg
        if not self.replay:
            return
        if self.earlier is not None and (msg.episode, msg.step) in self.earlier["experience"]:
            self.exp_pub.publish(self.earlier["experience"][(msg.episode, msg.step)])
            self.sent["earlier"] += 1
        if not (msg.terminated or msg.truncated):
            return
        if msg.episode >= 1:
            for (e, _), old in sorted(self.captured["experience"].items()):
                if e == 0:
                    self.exp_pub.publish(old)
                    self.sent["experiences"] += 1
        self.replay_statuses()

    def replay_statuses(self):
        """The first status of every agent and of the learner (version 0), the earlier run's, and a forged
        recorder status (unsigned: the recorder has written nothing)."""
        runs = [self.captured] + ([self.earlier] if self.earlier is not None else [])
        for captured in runs:
            for m, statuses in captured["agent_status"].items():
                self.status_pubs[m].publish(statuses[0])
                self.sent["statuses"] += 1
            if captured["learner_status"]:
                self.learner_status_pub.publish(captured["learner_status"][0])
                self.sent["statuses"] += 1
        self.recorder_status_pub.publish(UInt64MultiArray(data=[1, 1, 1, 0, 0] + [0] * 9))
        self.sent["recorder_statuses"] += 1


def run_participant(make, name: str, argv: list[str]) -> int:
    """``argv`` = N_UAVS OUT.json: spin ``make(node, n_uavs)`` (with a ``sent`` dict) on node ``name``,
    print "<name> up", write ``sent`` to OUT.json on SIGINT or SIGTERM (oversized_participant's too)."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    n_uavs, out = int(argv[0]), argv[1]
    rclpy.init()
    node = rclpy.create_node(name)
    participant = make(node, n_uavs)
    print(f"{name} up", flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        with open(out, "w") as f:
            json.dump(participant.sent, f)
    return 0


def main(argv: list[str]) -> int:
    return run_participant(Rogue, "rogue", argv)


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
