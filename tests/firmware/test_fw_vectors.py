"""The shared vectors through the Python binding of the C core (the C ctest replays them too)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from netsim_protocol.errors import LocalProtocolError, RemoteProtocolError
from netsim_protocol.node import NodeConfig

from netsim.cstack import node as fw

pytestmark = pytest.mark.skipif(not fw.available(),
                                reason="firmware binding netsim._firmware not built")

VECTORS = Path(__file__).resolve().parents[2] / "protocol" / "vectors"


def load(name):
    return json.loads((VECTORS / name).read_text())


@pytest.mark.parametrize("case", load("valid_packets.json"), ids=lambda c: c["name"])
def test_valid_frames_roundtrip_in_c(case):
    frame = bytes.fromhex(case["hex"])
    packet = fw.decode_frame(frame)
    assert fw.encode_frame(packet) == frame
    assert packet.sender_id == case["fields"]["sender_id"]
    assert len(packet.records) == len(case["fields"]["records"])
    for rec, want in zip(packet.records, case["fields"]["records"], strict=True):
        assert rec.mask == int(want["mask"], 16)
        assert rec.cells == bytes.fromhex(want["cells"])
        assert (rec.tile_id, rec.version, rec.fine, rec.quadrant, rec.refined) == (
            want["tile_id"], want["version"], want["fine"], want["quadrant"], want["refined"])


@pytest.mark.parametrize("case", load("invalid_packets.json"), ids=lambda c: c["name"])
def test_invalid_frames_rejected_in_c_with_the_vector_reason(case):
    with pytest.raises(RemoteProtocolError) as err:
        fw.decode_frame(bytes.fromhex(case["hex"]))
    assert err.value.reason == case["error"]
    assert err.value.code == case["code"]


@pytest.mark.parametrize("case", load("crc.json"), ids=lambda c: c["name"])
def test_crc_in_c(case):
    assert fw.crc16(bytes.fromhex(case["hex"])) == case["crc"]


def test_unsupported_configurations_name_the_field():
    for kwargs, field in (({"mapper": "logodds"}, "mapper"), ({"merge": "mean"}, "merge"),
                          ({"refine_slots": 3}, "refine_slots")):
        with pytest.raises(LocalProtocolError, match=field):
            fw.FirmwareNode(NodeConfig(robot_id=1, tiles_x=2, tiles_y=2, **kwargs))
    # Maps up to the wire's 65535 tiles (u16 ids) run on the firmware stack, each node's map
    # arrays sized by its own map (decision 0885); 40,000 tiles was beyond the old 16384 limit.
    node = fw.FirmwareNode(NodeConfig(robot_id=1, tiles_x=200, tiles_y=200))
    assert len(node.coarse_bytes()) == 200 * 200 * 64
    with pytest.raises(LocalProtocolError, match="tiles_x"):
        fw.FirmwareNode(NodeConfig(robot_id=1, tiles_x=256, tiles_y=256))
