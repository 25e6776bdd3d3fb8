"""qmacn_ros.fleet.auth, signing, key_files, guard and qmacn-keys without ROS: signatures checked against
independent computations.

Ed25519 signatures are checked with PyNaCl (libsodium), HMACs with ``cryptography``'s HMAC, and the
signed byte strings against encodings written out here field by field with ``struct``.
"""

from __future__ import annotations

import copy
import hashlib
import json
import os
import stat
import struct
import zlib
from types import SimpleNamespace

import numpy as np
import pytest
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives import hmac as crypto_hmac

from qmacn_ros.fleet import auth, guard, key_files, signing
from qmacn_ros.fleet.drops import DropCounter
from qmacn_ros.schema import ConfigError
from qmacn_ros.tools import keys as keys_cli

nacl_signing = pytest.importorskip("nacl.signing")

N_UAVS = 3
FRESH = struct.pack("<QQ", 0x1122334455667788, 0x0102030405060708)  # a stamp: run id, boot id


@pytest.fixture(scope="module")
def keys(tmp_path_factory):
    d = tmp_path_factory.mktemp("keys") / "fleet"
    key_files.make_keys(d, N_UAVS)
    return d


def _params(version=3, uav_id=1, seed=0):
    values = np.random.default_rng(seed).normal(size=12).astype(np.float32)
    return SimpleNamespace(version=version, uav_id=uav_id, architecture="quantum-actor:qubits=3,layers=1",
                           values=values, names=["w", "b"], ranks=bytes([2, 1]), shape_dims=[2, 4, 4],
                           checksum=zlib.crc32(values.astype("<f4").tobytes()), env_digest="0123abcd",
                           signature=b"")


def _move(uav_id=1, episode=2, step=7):
    return SimpleNamespace(episode=episode, step=step, uav_id=uav_id, action=3, policy_version=4,
                           action_probabilities=np.array([0.1, 0.2, 0.3, 0.25, 0.15], np.float32),
                           explored=False, signature=b"")


def _observation(uav_id=1):
    return SimpleNamespace(episode=2, step=7, uav_id=uav_id, values=np.arange(6, dtype=np.float32) * 10.5,
                           alive=True, explore=True, epsilon=0.25, env_digest="0123abcd", signature=b"")


def _experience(seed=0):
    rng = np.random.default_rng(seed)
    return SimpleNamespace(episode=1, step=5, num_uavs=N_UAVS, obs_dim=6,
                           state=rng.random(12, dtype=np.float32),
                           observations=rng.random(18, dtype=np.float32),
                           actions=bytes([0, 4, 2]), reward=1.5, next_state=rng.random(12, dtype=np.float32),
                           next_observations=rng.random(18, dtype=np.float32),
                           truncated=False, terminated=False,
                           env_digest="0123abcd", signature=b"")


def _raw_private(path):
    key = serialization.load_pem_private_key(path.read_bytes(), password=None)
    return key.private_bytes(serialization.Encoding.Raw, serialization.PrivateFormat.Raw,
                             serialization.NoEncryption())


def _raw_public(path):
    key = serialization.load_pem_public_key(path.read_bytes())
    return key.public_bytes(serialization.Encoding.Raw, serialization.PublicFormat.Raw)


def _crypto_hmac(key, data):
    h = crypto_hmac.HMAC(key, hashes.SHA256())
    h.update(data)
    return h.finalize()


def FRESH_OF(g):  # noqa: N802 (a constant-like helper): the stamp a guard puts on what it signs
    return struct.pack("<QQ", g.run_id, g.boot_id)


def _guards(keys):
    drops = {"agent": DropCounter(), "sim": DropCounter(), "learner": DropCounter()}
    agent = auth.agent_auth(True, str(keys), 1, drops=drops["agent"])
    sim = auth.sim_auth(True, str(keys), N_UAVS, drops=drops["sim"])
    learner = auth.learner_auth(True, str(keys), N_UAVS, drops=drops["learner"])
    return agent, sim, learner, drops


# ---------------------------------------------------------------------------- canonical bytes


def test_move_bytes_field_by_field():
    m = _move()
    expected = (b"qmacn/move/2\0" + FRESH + struct.pack("<IIBBQ", 2, 7, 1, 3, 4) + struct.pack("<I", 5)
                + np.array([0.1, 0.2, 0.3, 0.25, 0.15], "<f4").tobytes() + b"\x00")
    assert signing.move_bytes(m, FRESH) == expected


def test_observation_bytes_field_by_field():
    o = _observation()
    expected = (b"qmacn/observation/2\0" + FRESH + struct.pack("<IIB", 2, 7, 1) + struct.pack("<I", 6)
                + (np.arange(6, dtype="<f4") * 10.5).tobytes() + b"\x01\x01" + struct.pack("<f", 0.25)
                + struct.pack("<I", 8) + b"0123abcd")
    assert signing.observation_bytes(o, FRESH) == expected


def test_parameters_bytes_field_by_field():
    p = _params()
    def s(x):
        return struct.pack("<I", len(x.encode())) + x.encode()
    expected = (b"qmacn/actor-parameters/2\0" + FRESH + struct.pack("<QB", 3, 1) + s(p.architecture)
                + struct.pack("<I", 12) + p.values.astype("<f4").tobytes()
                + struct.pack("<I", 2) + s("w") + s("b")
                + struct.pack("<I", 2) + bytes([2, 1]) + struct.pack("<I", 3) + struct.pack("<3I", 2, 4, 4)
                + struct.pack("<I", p.checksum) + s("0123abcd"))
    assert signing.parameters_bytes(p, FRESH) == expected


def test_array_types_give_the_same_bytes():
    """array.array / list / numpy field values (what rclpy and the tests hand in) encode alike."""
    import array
    e1, e2 = _experience(), _experience()
    e2.state = array.array("f", e1.state.tobytes())
    e2.actions = array.array("B", e1.actions)
    e2.observations = [float(x) for x in e1.observations]
    assert signing.experience_bytes(e1, FRESH) == signing.experience_bytes(e2, FRESH)
    p1, p2 = _params(), _params()
    p2.ranks, p2.shape_dims = [2, 1], array.array("I", [2, 4, 4])
    assert signing.parameters_bytes(p1, FRESH) == signing.parameters_bytes(p2, FRESH)


# ---------------------------------------------------------------------------- signatures, independently


def test_parameter_signature_is_ed25519_checked_by_pynacl(keys):
    _, _, learner, _ = _guards(keys)
    p = learner.sign_parameters(_params())
    assert len(p.signature) == 16 + 64
    fresh, sig = p.signature[:16], p.signature[16:]
    assert fresh == struct.pack("<QQ", learner.run_id, learner.boot_id)
    assert learner.run_id == int((keys / "run.id").read_text(), 16)
    nacl_signing.VerifyKey(_raw_public(keys / "learner.pub")).verify(signing.parameters_bytes(p, fresh), sig)
    # Ed25519 is deterministic: libsodium with the same seed makes the same signature
    ref = nacl_signing.SigningKey(_raw_private(keys / "learner.key")).sign(
        signing.parameters_bytes(p, fresh)).signature
    assert ref == sig


def test_pynacl_signed_packet_accepted_by_agent(keys):
    agent, _, _, _ = _guards(keys)
    p = _params()
    fresh = struct.pack("<QQ", agent.run_id, 77)
    p.signature = fresh + nacl_signing.SigningKey(_raw_private(keys / "learner.key")).sign(
        signing.parameters_bytes(p, fresh)).signature
    assert agent.accept_parameters(p) == 77  # the learner's boot id, from the stamp
    assert agent.counts() == {}


def test_experience_hmac_checked_by_cryptography(keys):
    _, sim, learner, _ = _guards(keys)
    e = sim.sign_experience(_experience())
    key = bytes.fromhex((keys / "experience.key").read_text().strip())
    assert e.signature == FRESH_OF(sim) + _crypto_hmac(key, signing.experience_bytes(e, FRESH_OF(sim)))
    assert learner.accept_experience(e) == sim.boot_id
    other = copy.deepcopy(e)  # an agent's key is not the experience key
    other.signature = FRESH_OF(sim) + _crypto_hmac(bytes.fromhex((keys / "uav_1.key").read_text().strip()),
                                                   signing.experience_bytes(e, FRESH_OF(sim)))
    assert not learner.accept_experience(other)


def test_move_and_observation_hmac_checked_by_cryptography(keys):
    agent, sim, _, _ = _guards(keys)
    key = bytes.fromhex((keys / "uav_1.key").read_text().strip())
    m = agent.sign_move(_move())
    assert m.signature == FRESH_OF(agent) + _crypto_hmac(key, signing.move_bytes(m, FRESH_OF(agent)))
    assert sim.accept_move(m) == agent.boot_id
    o = sim.sign_observation(_observation())
    assert o.signature == FRESH_OF(sim) + _crypto_hmac(key, signing.observation_bytes(o, FRESH_OF(sim)))
    assert agent.accept_observation(o) == sim.boot_id


# ---------------------------------------------------------------------------- rejections


def test_rogue_parameter_packet_rejected(keys):
    """Altered values, re-checksummed, higher version: what a rogue can make without the learner's key."""
    agent, _, learner, drops = _guards(keys)
    genuine = learner.sign_parameters(_params(version=3))
    rogue = copy.deepcopy(genuine)
    rogue.values = genuine.values + np.float32(0.5)
    rogue.checksum = zlib.crc32(rogue.values.astype("<f4").tobytes())
    rogue.version = 99
    assert not agent.accept_parameters(rogue)
    relabelled = copy.deepcopy(genuine)
    relabelled.version = 4  # a genuine packet replayed as a newer version
    assert not agent.accept_parameters(relabelled)
    other_uav = copy.deepcopy(genuine)
    other_uav.uav_id = 2
    assert not agent.accept_parameters(other_uav)
    unsigned = copy.deepcopy(rogue)
    unsigned.signature = b""
    assert not agent.accept_parameters(unsigned)
    own_key = copy.deepcopy(rogue)  # signed with a key of the rogue's own
    from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey
    own_key.signature = genuine.signature[:16] + Ed25519PrivateKey.generate().sign(
        signing.parameters_bytes(own_key, genuine.signature[:16]))
    assert not agent.accept_parameters(own_key)
    assert agent.accept_parameters(genuine)
    assert agent.counts() == {"auth_bad_signature": 4, "auth_missing_signature": 1}
    assert drops["agent"].as_dict() == agent.counts()


@pytest.mark.parametrize("field,value", [("episode", 3), ("step", 8), ("uav_id", 2), ("action", 0),
                                         ("policy_version", 5), ("explored", True),
                                         ("action_probabilities", np.full(5, 0.2, np.float32))])
def test_every_move_field_is_covered(keys, field, value):
    agent, sim, _, _ = _guards(keys)
    m = agent.sign_move(_move())
    setattr(m, field, value)
    assert not sim.accept_move(m)


def test_move_accepted_only_under_its_own_uavs_key(keys):
    _, sim, _, _ = _guards(keys)
    agent0 = auth.agent_auth(True, str(keys), 0)
    m = agent0.sign_move(_move(uav_id=1))  # agent 0 speaking for UAV 1
    assert not sim.accept_move(m)
    m = agent0.sign_move(_move(uav_id=0))
    assert sim.accept_move(m)
    far = agent0.sign_move(_move(uav_id=7))  # no such UAV
    assert not sim.accept_move(far)
    assert sim.counts() == {"auth_bad_signature": 1, "auth_unknown_signer": 1}


def test_tampered_bytes_of_signatures_rejected(keys):
    agent, sim, learner, _ = _guards(keys)
    m = agent.sign_move(_move())
    e = sim.sign_experience(_experience())
    p = learner.sign_parameters(_params())
    for i in range(0, 64, 7):
        bad = copy.deepcopy(p)
        sig = bytearray(p.signature)
        sig[i] ^= 0x01
        bad.signature = bytes(sig)
        assert not agent.accept_parameters(bad)
    for i in range(32):
        for msg, accept in ((m, sim.accept_move), (e, learner.accept_experience)):
            bad = copy.deepcopy(msg)
            sig = bytearray(msg.signature)
            sig[i] ^= 0x80
            bad.signature = bytes(sig)
            assert not accept(bad)


def test_tampered_experience_and_observation_rejected(keys):
    agent, sim, learner, _ = _guards(keys)
    e = sim.sign_experience(_experience())
    for field, value in (("reward", 9.0), ("step", 6), ("truncated", True), ("terminated", True),
                         ("actions", bytes([1, 4, 2])), ("env_digest", "ffff0000")):
        bad = copy.deepcopy(e)
        setattr(bad, field, value)
        assert not learner.accept_experience(bad), field
    bad = copy.deepcopy(e)
    bad.next_state = e.next_state.copy()
    bad.next_state[3] += 1.0
    assert not learner.accept_experience(bad)
    o = sim.sign_observation(_observation())
    for field, value in (("epsilon", 0.5), ("alive", False), ("step", 99), ("env_digest", "ffff0000")):
        bad = copy.deepcopy(o)
        setattr(bad, field, value)
        assert not agent.accept_observation(bad), field
    assert not agent.accept_observation(sim.sign_observation(_observation(uav_id=2)))  # another UAV's


def test_signature_of_one_type_does_not_verify_as_another(keys):
    """Domain tags: an agent's signed Move bytes can never pass for an Observation of the same UAV."""
    agent, _, _, _ = _guards(keys)
    key = bytes.fromhex((keys / "uav_1.key").read_text().strip())
    o = _observation()
    fresh = struct.pack("<QQ", agent.run_id, 5)
    o.signature = fresh + signing.hmac_tag(key, signing.move_bytes(_move(), fresh))
    assert agent.accept_observation(o) is None


def test_disabled_guards_accept_everything_and_only_stamp():
    """Off: nothing is checked or signed, but the stamp (run 0, the sender's boot) still travels, so the
    receivers' order checks work the same; a message without one (an old bag's) has boot 0."""
    agent = auth.agent_auth(False, "", 1, boot_id=41)
    sim = auth.sim_auth(False, "", N_UAVS, boot_id=42)
    learner = auth.learner_auth(False, "", boot_id=43)
    assert agent.accept_parameters(_params()) == 0 and agent.accept_observation(_observation()) == 0
    assert sim.accept_move(_move()) == 0 and learner.accept_experience(_experience()) == 0
    assert agent.sign_move(_move()).signature == struct.pack("<QQ", 0, 41)
    assert learner.sign_parameters(_params()).signature == struct.pack("<QQ", 0, 43)
    assert sim.sign_experience(_experience()).signature == struct.pack("<QQ", 0, 42)
    assert learner.accept_experience(sim.sign_experience(_experience())) == 42
    assert sim.accept_move(agent.sign_move(_move())) == 41


def test_enabled_without_keys_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match=r"agent.key_dir.*authenticate:=false"):
        auth.agent_auth(True, "", 0)
    with pytest.raises(ConfigError, match=r"sim.key_dir.*not found"):
        auth.sim_auth(True, str(tmp_path), 2)
    key_files.make_keys(tmp_path / "k", 2)
    with pytest.raises(ConfigError, match=r"sim.key_dir.*uav_2.key"):
        auth.sim_auth(True, str(tmp_path / "k"), 3)


# ---------------------------------------------------------------------------- key files


def test_key_files_modes_and_manifest(keys):
    assert stat.S_IMODE(os.stat(keys).st_mode) == 0o700
    private = ["learner.key", "experience.key", "recorder.sign"]
    private += [f"uav_{m}.{x}" for m in range(N_UAVS) for x in ("key", "sign")]
    for name in private:
        assert stat.S_IMODE(os.stat(keys / name).st_mode) == 0o600, name
    for name in ["learner.pub", "recorder.pub", "run.id"] + [f"uav_{m}.pub" for m in range(N_UAVS)]:
        assert stat.S_IMODE(os.stat(keys / name).st_mode) == 0o644
    manifest = json.loads((keys / "fleet.json").read_text())
    assert manifest["n_uavs"] == N_UAVS
    for role in ["learner", "recorder"] + [f"uav_{m}" for m in range(N_UAVS)]:
        assert manifest["public_keys"][role]["sha256"] == hashlib.sha256(
            _raw_public(keys / f"{role}.pub")).hexdigest()
    hmac_keys = {(keys / f"uav_{m}.key").read_text() for m in range(N_UAVS)}
    assert len(hmac_keys) == N_UAVS  # one key per UAV
    publics = {_raw_public(keys / f"uav_{m}.pub") for m in range(N_UAVS)}
    publics.add(_raw_public(keys / "learner.pub"))
    assert len(publics) == N_UAVS + 1


def test_loose_private_key_refused(tmp_path):
    key_files.make_keys(tmp_path, 1)
    os.chmod(tmp_path / "learner.key", 0o644)
    with pytest.raises(ConfigError, match=r"learner.key_dir.*chmod 600"):
        auth.learner_auth(True, str(tmp_path))
    os.chmod(tmp_path / "learner.key", 0o600)
    (tmp_path / "uav_0.key").write_text("not hex\n")
    with pytest.raises(ConfigError, match="32-byte hex"):
        auth.agent_auth(True, str(tmp_path), 0)


def test_qmacn_keys_cli(tmp_path, capsys):
    d = tmp_path / "run" / "keys"
    assert keys_cli.main([str(d), "--uavs", "2"]) == 0
    assert sorted(p.name for p in d.iterdir()) == ["experience.key", "fleet.json", "learner.key",
                                                   "learner.pub", "recorder.pub", "recorder.sign", "run.id",
                                                   "uav_0.key", "uav_0.pub", "uav_0.sign",
                                                   "uav_1.key", "uav_1.pub", "uav_1.sign"]
    before = (d / "learner.key").read_bytes()
    assert keys_cli.main([str(d), "--uavs", "2"]) == 1  # never overwrites silently
    assert "--force" in capsys.readouterr().out
    assert (d / "learner.key").read_bytes() == before
    assert keys_cli.main([str(d), "--uavs", "2", "--force"]) == 0
    assert (d / "learner.key").read_bytes() != before
    assert stat.S_IMODE(os.stat(d / "learner.key").st_mode) == 0o600
    assert keys_cli.main([str(tmp_path / "default")]) == 0  # the default profile's UAV count
    assert json.loads((tmp_path / "default" / "fleet.json").read_text())["n_uavs"] >= 1


# ---------------------------------------------------------------------------- status messages


def test_status_words_signed_and_checked_by_pynacl(keys):
    agent, sim, learner, _ = _guards(keys)
    words = [12345678901234, 7]
    signed = agent.sign_status(words)
    assert signed[:2] == words and signed[2] == agent.run_id and len(signed) == 2 + 1 + 8
    sig = struct.pack("<8Q", *signed[3:])
    expected_bytes = (b"qmacn/status/2\0" + struct.pack("<I", 5) + b"agent"
                      + struct.pack("<iQI", 1, agent.run_id, 2) + struct.pack("<2Q", *words))
    assert signing.status_bytes("agent", 1, agent.run_id, words) == expected_bytes
    nacl_signing.VerifyKey(_raw_public(keys / "uav_1.pub")).verify(expected_bytes, sig)
    assert sim.accept_status("AgentStatus", signed, 1) == words
    assert learner.accept_agent_status(signed) == words  # any agent's key (the learner's topic loop)
    assert learner.accept_agent_status(signed, 1) == words
    lw = learner.sign_status([5, 2, 3])
    assert sim.accept_status("LearnerStatus", lw) == [5, 2, 3]
    recorder = auth.recorder_auth(True, str(keys))
    rw = recorder.sign_status([4, 1, 0, 0, 0])
    nacl_signing.VerifyKey(_raw_public(keys / "recorder.pub")).verify(
        signing.status_bytes("recorder", -1, recorder.run_id, [4, 1, 0, 0, 0]), struct.pack("<8Q", *rw[6:]))
    assert sim.accept_status("RecorderStatus", rw) == [4, 1, 0, 0, 0]
    assert sim.accept_status("RecorderStatus", [1, 1, 0, 0, 0]) is None  # unsigned: no longer taken
    assert sim.accept_status("RecorderStatus", lw) is None  # the learner's signature as the recorder's


def test_forged_status_rejected(keys):
    agent, sim, learner, _ = _guards(keys)
    signed = agent.sign_status([99, 3])
    assert sim.accept_status("AgentStatus", signed, 0) is None  # UAV 1's status on UAV 0's topic
    assert sim.accept_status("AgentStatus", signed, 9) is None  # no such UAV
    raised = list(signed)
    raised[1] = 2**40  # a far newer version
    assert sim.accept_status("AgentStatus", raised, 1) is None
    assert learner.accept_agent_status(raised) is None
    assert sim.accept_status("AgentStatus", [99, 3], 1) is None  # unsigned
    assert sim.accept_status("LearnerStatus", signed) is None  # an agent's signature as the learner's
    assert sim.counts() == {"auth_bad_signature": 3, "auth_missing_signature": 1, "auth_unknown_signer": 1}
    off = auth.sim_auth(False, "", N_UAVS)
    assert off.accept_status("AgentStatus", [99, 3], 1) == [99, 3]
    assert auth.agent_auth(False, "", 1).sign_status([99, 3]) == [99, 3]


# ---------------------------------------------------------------------------- counting and logging


def test_rate_limited_log_with_a_fake_clock():
    now = [0.0]
    lines = []
    log = guard.RateLimitedLog(lines.append, interval_s=1.0, clock=lambda: now[0])
    assert log("a")
    now[0] = 0.5
    assert not log("b")
    assert not log("c")
    now[0] = 1.2
    assert log("d")
    assert lines == ["a", "d (+2 more rejections not logged)"]


def test_guard_counts_every_rejection_but_logs_at_a_rate(keys):
    now = [0.0]
    lines = []
    drops = DropCounter()
    sim = auth.sim_auth(True, str(keys), N_UAVS, drops=drops, log=lines.append, interval_s=1.0,
                        clock=lambda: now[0])
    for _ in range(50):
        sim.accept_move(_move())  # unsigned
    assert sim.counts() == {"auth_missing_signature": 50}
    assert drops["auth_missing_signature"] == 50
    assert len(lines) == 1 and "move of UAV 1 for (2, 7)" in lines[0]
