"""Authenticated frames in Python: the vectors, each rejection before any merge, the replay
state's persistence, the sender counter, and SecureNode around a real Node."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from netsim_protocol._generated import AUTH_TRAILER_BYTES, ERROR_CODES
from netsim_protocol.atop import Beam
from netsim_protocol.auth import (
    TEST_KEY,
    AuthConfig,
    ReplayState,
    SecureNode,
    SenderCounter,
    make_counter,
    open_frame,
    record_budget,
    seal_frame,
    split_counter,
)
from netsim_protocol.codec import decode_packet
from netsim_protocol.crc import crc16
from netsim_protocol.errors import LocalProtocolError, RemoteProtocolError
from netsim_protocol.node import Node, NodeConfig
from netsim_protocol.records import Pose

VECTORS = json.loads((Path(__file__).resolve().parents[2]
                      / "protocol/vectors/auth/auth_packets.json").read_text())
AUTH_REASONS = {"bad_tag", "replay", "unknown_sender", "unauthenticated"}
ROSTER = (1, 2, 3, 7)
CFG = AuthConfig(TEST_KEY, ROSTER)
POSE = Pose(30, 40, 0)


def _open(case):
    replay = ReplayState(case["roster"])
    for s, v in case["replay"]:
        replay.accept(s, v)
    cfg = AuthConfig(bytes.fromhex(case["key"]), tuple(case["roster"]))
    o = open_frame(bytes.fromhex(case["hex"]), cfg.key, cfg.roster_set(), replay)
    decode_packet(o.plain)
    return o


@pytest.mark.parametrize("case", VECTORS, ids=[v["name"] for v in VECTORS])
def test_auth_vectors(case):
    if case["error"] is None:
        o = _open(case)
        assert o.plain.hex() == case["plain"] and o.counter == case["counter"]
        assert seal_frame(o.plain, TEST_KEY, o.counter).hex() == case["hex"]
    else:
        with pytest.raises(RemoteProtocolError) as info:
            _open(case)
        assert info.value.reason == case["error"]
        assert info.value.code == case["code"]


def test_vectors_reach_every_auth_reason_and_the_trailer_cases():
    errors = {v["error"] for v in VECTORS}
    assert AUTH_REASONS <= errors
    assert {"short", "crc", "range", "bad_flags"} <= errors
    assert any(v["name"].startswith("short_trailer") for v in VECTORS)
    assert sum(v["error"] is None for v in VECTORS) >= 3


def _mapping_node(robot_id, budget=110 - AUTH_TRAILER_BYTES):
    node = Node(NodeConfig(robot_id, 3, 3, budget_bytes=budget))
    return node


def _beams(k):
    return [Beam(10 + k, 10, 10 + k + 20, 30, True), Beam(12, 11 + k, 40, 11 + k, True)]


def _sealed_frames(n=4, sender=1, epoch=2):
    tx = SecureNode(_mapping_node(sender), CFG, boot_epoch=epoch)
    return [tx.on_tick(k * 50, POSE, _beams(k))[0] for k in range(n)]


def test_secure_node_round_trip_and_wire_budget():
    frames = _sealed_frames()
    assert all(len(f) <= 110 for f in frames)
    assert max(len(f) for f in frames) > 40  # they carry records
    rx = SecureNode(_mapping_node(2), CFG)
    plain_rx = _mapping_node(3)
    for f in frames:
        rx.on_packet(f, 0)
        plain_rx.on_packet(open_frame(f, TEST_KEY, CFG.roster_set(), ReplayState(ROSTER)).plain, 0)
    assert rx.frames_applied == 4
    assert rx.grid == plain_rx.grid
    assert sum(rx.rejected.values()) == 0
    assert rx.replay.last(1) == make_counter(2, 3)


def _tamper_tag(f):
    b = bytearray(f)
    b[-3] ^= 0x40
    b[-2:] = crc16(bytes(b[:-2])).to_bytes(2, "little")
    return bytes(b)


@pytest.mark.parametrize("attack,reason", [
    ("bad_tag", "bad_tag"), ("wrong_key", "bad_tag"), ("replay", "replay"),
    ("unknown_sender", "unknown_sender"), ("plain", "unauthenticated"),
    ("truncated", "short")])
def test_each_rejection_changes_nothing(attack, reason):
    frames = _sealed_frames()
    rx = SecureNode(_mapping_node(2), CFG)
    rx.on_packet(frames[0], 0)  # something accepted first, so the replay case is real
    before_grid = rx.grid.copy()
    before_replay = rx.replay.export_bytes()
    if attack == "bad_tag":
        bad = _tamper_tag(frames[1])
    elif attack == "wrong_key":
        plain = open_frame(frames[1], TEST_KEY, CFG.roster_set(), ReplayState(ROSTER)).plain
        bad = seal_frame(plain, bytes(16), make_counter(9, 0))
    elif attack == "replay":
        bad = frames[0]
    elif attack == "unknown_sender":
        bad = _sealed_frames(2, sender=9)[1]
    elif attack == "plain":
        bad = _mapping_node(1).on_tick(0, POSE, _beams(1))[0]
    else:
        bad = crc_fixed = frames[0][:20]
        bad = crc_fixed + crc16(crc_fixed).to_bytes(2, "little")
    rx.on_packet(bad, 0)
    assert rx.rejected[reason] == 1
    assert sum(rx.rejected.values()) == 1
    assert rx.grid == before_grid
    assert rx.replay.export_bytes() == before_replay
    assert rx.frames_applied == 1


def test_a_frame_the_node_rejects_does_not_advance_the_replay_state():
    # A correctly sealed frame naming a tile outside the receiver's smaller map: the node
    # rejects it (range), so its counter stays acceptable.
    tx = SecureNode(Node(NodeConfig(1, 6, 6, budget_bytes=96)), CFG)
    far = [Beam(70, 70, 90, 90, True)]
    frames = [tx.on_tick(k, POSE, far)[0] for k in range(2)]
    rx = SecureNode(_mapping_node(2), CFG)
    rx.on_packet(frames[1], 0)
    assert rx.rejected["range"] == 1 and rx.replay.last(1) is None


def test_replay_state_export_import_survives_a_reboot():
    frames = _sealed_frames(3)
    rx = SecureNode(_mapping_node(2), CFG)
    for f in frames[:2]:
        rx.on_packet(f, 0)
    saved = rx.replay.export_bytes()
    rebooted = SecureNode(_mapping_node(2), CFG, replay=ReplayState.import_bytes(saved))
    rebooted.on_packet(frames[1], 0)
    assert rebooted.rejected["replay"] == 1
    rebooted.on_packet(frames[2], 0)
    assert rebooted.frames_applied == 1
    with pytest.raises(LocalProtocolError, match="replay state"):
        ReplayState.import_bytes(saved[:-1])


def test_sender_reboot_with_a_new_epoch_is_accepted():
    rx = SecureNode(_mapping_node(2), CFG)
    for f in _sealed_frames(3, epoch=4):
        rx.on_packet(f, 0)
    for f in _sealed_frames(2, epoch=5):  # the robot rebooted: frame count restarts
        rx.on_packet(f, 0)
    assert rx.frames_applied == 5
    for f in _sealed_frames(2, epoch=4):  # an old epoch (NVS write lost) is dropped
        rx.on_packet(f, 0)
    assert rx.rejected["replay"] == 2


def test_counter_layout_and_exhaustion():
    assert make_counter(1, 0) == 1 << 24
    assert split_counter(make_counter(77, 12345)) == (77, 12345)
    sc = SenderCounter(3)
    assert [sc.next(), sc.next()] == [3 << 24, (3 << 24) + 1]
    sc.frames = 1 << 24
    with pytest.raises(LocalProtocolError, match="exhausted"):
        sc.next()
    with pytest.raises(LocalProtocolError, match="epoch"):
        SenderCounter(1 << 24)


def test_bad_user_input_names_the_field():
    with pytest.raises(LocalProtocolError, match="AuthConfig.key"):
        AuthConfig(b"short", ROSTER)
    with pytest.raises(LocalProtocolError, match="roster"):
        AuthConfig(TEST_KEY, (1, 65535))
    with pytest.raises(LocalProtocolError, match="duplicates"):
        AuthConfig(TEST_KEY, (1, 1))
    with pytest.raises(LocalProtocolError, match="budget_bytes"):
        record_budget(90)
    assert record_budget(110) == 96
    with pytest.raises(LocalProtocolError, match="counter"):
        seal_frame(_mapping_node(1).on_tick(0, POSE, [])[0], TEST_KEY, 1 << 48)


def test_plain_decoder_still_rejects_auth_frames_as_bad_flags():
    with pytest.raises(RemoteProtocolError) as info:
        decode_packet(_sealed_frames(1)[0])
    assert info.value.reason == "bad_flags"


@settings(max_examples=300, deadline=None)
@given(data=st.binary(max_size=200))
def test_open_is_total_on_garbage(data):
    try:
        open_frame(data, TEST_KEY, CFG.roster_set(), ReplayState(ROSTER))
    except RemoteProtocolError as err:
        assert err.reason in ERROR_CODES


def test_replay_state_is_sized_by_the_roster_and_refuses_another_roster():
    # Decision 0812: one 8-byte entry per roster id (u16 id, u48 next), ascending.
    rp = ReplayState((60000, 4, 300))
    assert rp.roster == (4, 300, 60000)
    rp.accept(300, 9)
    data = rp.export_bytes()
    assert len(data) == 3 * 8
    assert data[8:10] == (300).to_bytes(2, "little") and data[10:16] == (10).to_bytes(6, "little")
    assert ReplayState.import_bytes(data, (4, 300, 60000)).last(300) == 9
    with pytest.raises(LocalProtocolError, match="another roster"):
        ReplayState.import_bytes(data, (4, 300))
    with pytest.raises(LocalProtocolError, match="roster id"):
        rp.accept(5, 1)
    assert not rp.acceptable(5, 10**6)
    with pytest.raises(LocalProtocolError, match="exactly the roster"):
        SecureNode(_mapping_node(2), CFG, replay=ReplayState((1, 2)))
