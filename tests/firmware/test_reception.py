"""Reception in one C call per frame (ns_bind_deliver, FirmwareReception; decision 0842).

The batch must leave every robot exactly as one ns_robot_on_packet per delivered receiver
would: the map, the rejection counts, the neighbour table and the accepted-frame count, for
good frames, frames a codec check refuses (CRC, truncation) and frames only some receivers
refuse (a tile outside a smaller map).
"""

from __future__ import annotations

import pytest
from netsim_protocol import fixed as fx
from netsim_protocol.atop import Beam
from netsim_protocol.ekf import EkfConfig
from netsim_protocol.errors import LocalProtocolError
from netsim_protocol.node import NodeConfig
from netsim_protocol.records import Pose
from netsim_protocol.tfc import TfcConfig

from netsim.cstack import node as fw

pytestmark = pytest.mark.skipif(not fw.available(), reason="firmware binding not built")

if fw.available():
    from netsim._firmware import ffi, lib

    from netsim.cstack.reception import FirmwareReception
    from netsim.cstack.robot import FirmwareTableView, ekf_config_q
    from netsim.cstack.tfc import tfc_config_c


_KEEP: dict[object, object] = {}


def _robot(robot_id: int, tiles: int):
    node = fw.FirmwareNode(NodeConfig(robot_id=robot_id, tiles_x=tiles, tiles_y=tiles))
    rcfg = ffi.new("ns_robot_config_t *")
    rcfg.n_beams, rcfg.max_range_mm, rcfg.envelope_cm = 4, 300, 5
    rcfg.nbr_max_age_ms = 2000
    r = ffi.new("ns_robot_t *")
    n_bytes = lib.ns_robot_arena_bytes(tiles, tiles)
    arena = ffi.new("uint64_t[]", n_bytes // 8)
    assert lib.ns_robot_init(r, rcfg, ekf_config_q(EkfConfig()), tfc_config_c(TfcConfig()),
                             node._node, arena, n_bytes, fx.from_int(8), fx.from_int(8), 0, 1,
                             1) == lib.NS_OK
    node.attach_robot(r)
    _KEEP[r] = arena  # the arena lives as long as the robot
    return node, r


def _frames() -> list[bytes]:
    """Frames of mapping peers: good ones, corrupt ones, and one from a larger map."""
    out = []
    for peer_id, tiles in ((7, 3), (8, 2), (9, 6)):
        peer = fw.FirmwareNode(NodeConfig(robot_id=peer_id, tiles_x=tiles, tiles_y=tiles))
        for k in range(6):
            y = 10 + 7 * k + peer_id
            beams = [Beam(5, y, 5 + 20 * tiles + 3 * k, y + k, True),
                     Beam(8 * tiles * 2 + k, 5, 2 * k, 8 * tiles + k, k % 2 == 0)]
            out.append(peer.on_tick(100 * k, Pose(20 + k, 30 + peer_id, 4 * k), beams)[0])
    good = out[2]
    out.append(good[:-1] + bytes([good[-1] ^ 0x5A]))  # CRC
    out.append(good[: len(good) // 2])  # truncated
    out.append(b"")
    return out


def _state(node, r):
    return (node.coarse_bytes(), node.rejected, node.frames_applied, int(r.frames_accepted),
            FirmwareTableView(ffi.addressof(r.table)).positions_cm(10_000))


def test_one_call_per_frame_equals_one_on_packet_per_receiver():
    # Stations 0..4: robots on a 3 x 3 map, one on a 2 x 2 map (refuses the larger tiles);
    # station 2 is not served (a passive station), 5 is beyond the last robot's index.
    sizes = {0: 3, 1: 3, 3: 2, 4: 3}
    ref = {s: _robot(s + 1, t) for s, t in sizes.items()}
    bat = {s: _robot(s + 1, t) for s, t in sizes.items()}
    batch = FirmwareReception(6)
    for s, (_node, r) in bat.items():
        batch.add(s, r, _node)
    receivers = [4, 2, 0, 3, 1]
    for k, frame in enumerate(_frames()):
        outcomes = bytearray([0, 0, 2 if k % 3 == 0 else 0, 0, 1 if k % 4 == 1 else 0])
        now_us = 1_000_000 + 50_000 * k + 17
        for r_, o in zip(receivers, outcomes, strict=True):
            if o == 0 and r_ in ref:
                lib.ns_robot_on_packet(ref[r_][1], frame, len(frame), now_us // 1000)
        batch.on_frames(frame, now_us, receivers, outcomes)
        for s in sizes:
            assert _state(*bat[s]) == _state(*ref[s]), (k, s)
    # the cases happened: merges, codec refusals, a map refusal and accepted frames
    assert sum(ref[3][0].rejected.values()) > sum(ref[0][0].rejected.values()) > 0
    assert ref[3][0].rejected["range"] > 0 and ref[0][0].rejected["crc"] > 0
    assert all(ref[s][0].frames_applied > 0 for s in sizes)
    assert ref[0][0].coarse_bytes() != bytes(len(ref[0][0].coarse_bytes()))


def test_deliver_refuses_bad_calls_before_changing_anything():
    node, r = _robot(1, 3)
    robots = ffi.new("ns_robot_t *[]", [r])
    frame = _frames()[0]
    before = _state(node, r)
    ok = ffi.new("uint8_t[]", [0, 0])
    assert lib.ns_bind_deliver(robots, 1, frame, len(frame), 0, [0, 1], ok, 2) == lib.NS_ERR_ARG
    assert lib.ns_bind_deliver(robots, 1, frame, len(frame), 0, ffi.NULL, ok, 1) == lib.NS_ERR_ARG
    assert lib.ns_bind_deliver(ffi.NULL, 1, frame, len(frame), 0, [0], ok, 1) == lib.NS_ERR_ARG
    assert _state(node, r) == before
    assert lib.ns_bind_deliver(robots, 1, frame, len(frame), 0, ffi.NULL, ffi.NULL, 0) == \
        lib.NS_OK
    batch = FirmwareReception(2)
    batch.add(0, r, node)
    with pytest.raises(LocalProtocolError, match="already served"):
        batch.add(0, r, node)
    with pytest.raises(LocalProtocolError, match="station must be in 0..1"):
        batch.add(2, r, node)
    with pytest.raises(LocalProtocolError, match="ns_bind_deliver refused"):
        batch.on_frames(frame, 0, [0, 5], bytearray(2))
    assert _state(node, r) == before


def test_frame_check_then_on_checked_equals_on_packet():
    frames = _frames()
    a = fw.FirmwareNode(NodeConfig(robot_id=1, tiles_x=3, tiles_y=3))
    b = fw.FirmwareNode(NodeConfig(robot_id=1, tiles_x=3, tiles_y=3))
    chk = ffi.new("ns_frame_check_t *")
    for frame in frames:
        e1 = lib.ns_node_on_packet(a._node, frame, len(frame), 0)
        verdict = lib.ns_frame_check(frame, len(frame), chk)
        assert verdict == chk.err
        assert lib.ns_node_on_checked(b._node, chk) == e1
        assert a.rejected == b.rejected and a.coarse_bytes() == b.coarse_bytes()
    assert lib.ns_node_on_checked(ffi.NULL, chk) == lib.NS_ERR_ARG
    assert lib.ns_node_on_checked(a._node, ffi.NULL) == lib.NS_ERR_ARG
    assert lib.ns_frame_check(frames[0], len(frames[0]), ffi.NULL) == lib.NS_ERR_ARG


def test_on_decoded_equals_on_checked():
    """Records decoded once (ns_bind_deliver's path, decision 1010) merge as on_checked's."""
    frames = _frames()
    a = fw.FirmwareNode(NodeConfig(robot_id=1, tiles_x=3, tiles_y=3))
    b = fw.FirmwareNode(NodeConfig(robot_id=1, tiles_x=3, tiles_y=3))
    chk = ffi.new("ns_frame_check_t *")
    hdr = ffi.new("ns_header_t *")
    recs = ffi.new("ns_record_t[]", 255)
    n, n_dig = ffi.new("size_t *"), ffi.new("size_t *")
    dig = ffi.new("ns_digest_entry_t[]", 255)
    merged = 0
    for frame in frames:
        verdict = lib.ns_frame_check(frame, len(frame), chk)
        e1 = lib.ns_node_on_checked(a._node, chk)
        n[0] = 0
        if verdict == lib.NS_OK:
            assert lib.ns_bind_decode(frame, len(frame), hdr, recs, 255, n, dig, 255,
                                      n_dig) == lib.NS_OK
            # a wrong count is the caller's mistake: refused, nothing counted
            before = b.rejected
            assert lib.ns_node_on_decoded(b._node, chk, recs, n[0] + 1) == lib.NS_ERR_ARG
            assert b.rejected == before
            merged += n[0]
        assert lib.ns_node_on_decoded(b._node, chk, recs, n[0]) == e1
        assert a.rejected == b.rejected and a.coarse_bytes() == b.coarse_bytes()
    assert merged > 0 and a.coarse_bytes() != bytes(len(a.coarse_bytes()))
    assert lib.ns_node_on_decoded(ffi.NULL, chk, recs, 0) == lib.NS_ERR_ARG
    assert lib.ns_node_on_decoded(a._node, ffi.NULL, recs, 0) == lib.NS_ERR_ARG


def test_a_firmware_run_receives_through_the_batch(monkeypatch):
    from netsim.agents.firmware import FirmwareRobotAgent
    from netsim.runs.engine_run import run_simulation
    from netsim.scenario import load_scenario

    calls = []
    orig = FirmwareReception.on_frames

    def counting(self, frame, now_us, receivers, outcomes):
        calls.append(len(receivers))
        return orig(self, frame, now_us, receivers, outcomes)

    def never(self, frame, now_us, rssi_dbm):
        raise AssertionError("per-receiver on_frame called in a batched run")
    monkeypatch.setattr(FirmwareReception, "on_frames", counting)
    monkeypatch.setattr(FirmwareRobotAgent, "on_frame", never)
    result = run_simulation(load_scenario(None, robots=4, duration=1.5, seed=3,
                                          stack="firmware"))
    assert calls and result.summary["packets_delivered"] > 0
    frames_with_rx = int((result.packets["n_delivered"] > 0).sum())
    assert len(calls) == frames_with_rx
