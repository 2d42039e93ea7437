"""`netsim run --pcap`: every frame on air as pcapng in its radio's framing, and the Lua
dissector generated from the spec decodes what `decode_packet` decodes (run with tshark)."""

import shutil
import struct
import subprocess
from pathlib import Path

import pandas as pd
import pytest
from netsim_protocol.codec import decode_packet, record_encoding

from netsim.cli import main
from netsim.reports.pcap import LINK_TYPES, ble_crc24

REPO = Path(__file__).resolve().parents[3]
LUA = REPO / "protocol" / "wireshark" / "netsim.lua"
RADIOS = ("espnow-v1", "ieee802154", "ble-ext-adv")


def read_pcapng(path: Path) -> tuple[int, list[tuple[int, bytes, list[str]]]]:
    """(link type, [(time_us, data, comments)]): a reader for what pcap.py writes."""
    raw = path.read_bytes()
    off, link, packets = 0, None, []
    while off < len(raw):
        btype, n = struct.unpack_from("<II", raw, off)
        body = raw[off + 8: off + n - 4]
        assert struct.unpack_from("<I", raw, off + n - 4)[0] == n
        if btype == 1:
            link = struct.unpack_from("<H", body, 0)[0]
        elif btype == 6:
            _, hi, lo, cap, orig = struct.unpack_from("<IIIII", body, 0)
            data = body[20:20 + cap]
            opt, comments = 20 + cap + (-cap % 4), []
            while opt + 4 <= len(body):
                code, ln = struct.unpack_from("<HH", body, opt)
                if code == 0:
                    break
                if code == 1:
                    comments.append(body[opt + 4: opt + 4 + ln].decode())
                opt += 4 + ln + (-ln % 4)
            assert cap == orig
            packets.append((hi << 32 | lo, data, comments))
        off += n
    assert link is not None
    return link, packets


def unwrap(radio: str, data: bytes) -> bytes:
    """The netsim frame inside one link-layer frame (independent of the Lua's search)."""
    kind = LINK_TYPES[radio][1]
    if kind == "espnow":
        assert data[0] == 0xD0 and data[4:10] == b"\xff" * 6  # action frame to broadcast
        assert data[24] == 127 and data[25:28] == b"\x18\xfe\x34"  # vendor specific, Espressif
        out, off = b"", 32
        while off < len(data):
            eid, ln = data[off], data[off + 1]
            assert eid == 221 and data[off + 2:off + 7] == b"\x18\xfe\x34\x04\x01"
            out += data[off + 7: off + 2 + ln]
            off += 2 + ln
        return out
    if kind == "ieee802154":
        assert struct.unpack_from("<HBHH", data, 0)[0::2] == (0x8841, 0x4E53)
        return data[9:]
    assert struct.unpack_from("<I", data, 0)[0] == 0x8E89BED6 and data[4] & 15 == 7
    pdu = data[4:-3]
    assert data[-3:] == ble_crc24(pdu) and pdu[1] == len(pdu) - 2
    ad = 7 + (data[6] & 63)
    assert data[ad + 1] == 0xFF and data[ad + 2:ad + 4] == b"\xff\xff"
    return data[ad + 4: ad + 1 + data[ad]]


def _run(tmp_path: Path, radio: str, duration: str = "2") -> tuple[Path, Path]:
    out, pcap = tmp_path / radio, tmp_path / f"{radio}.pcapng"
    assert main(["run", "--robots", "3", "--duration", duration, "--set",
                 f"radio.profile={radio}", "--out", str(out), "--pcap", str(pcap),
                 "--no-progress", "--no-gif", "--json"]) == 0
    return out, pcap


@pytest.mark.parametrize("radio", RADIOS)
def test_pcap_holds_every_frame_on_air_with_its_bytes_and_outcomes(tmp_path, radio, capsys):
    out, pcap = _run(tmp_path, radio)
    capsys.readouterr()
    link, pkts = read_pcapng(pcap)
    assert link == LINK_TYPES[radio][0]
    frames = pd.read_parquet(out / "packets.parquet")
    on_air = frames[frames["start_us"] >= 0].sort_values(["start_us", "frame_id"])
    assert [t for t, _, _ in pkts] == list(on_air["start_us"])  # simulated time from 0
    for (_, data, comments), (fid, sender, nbytes, ndel) in zip(
            pkts, on_air[["frame_id", "sender", "bytes", "n_delivered"]].itertuples(index=False),
            strict=True):
        frame = unwrap(radio, data)
        assert len(frame) == nbytes
        assert decode_packet(frame).sender_id == sender
        assert comments[0] == f"netsim frame {fid} from robot {sender}"
        assert sum(": delivered (" in c for c in comments) == ndel


def test_dissector_is_generated_from_the_spec():
    from netsim_protocol import gen

    assert gen.render_all()[gen.LUA_PATH] == LUA.read_text(encoding="utf-8")
    text = LUA.read_text(encoding="utf-8")
    assert "local HEADER_BYTES = 11" in text and "register_postdissector(p)" in text


FIELDS = ("netsim.flags", "netsim.version", "netsim.sender_id", "netsim.seq",
          "netsim.pose_x_cm", "netsim.pose_y_cm", "netsim.pose_heading", "netsim.record_count",
          "netsim.record.tile_id", "netsim.record.version", "netsim.record.enc",
          "netsim.record.fine", "netsim.record.quadrant", "netsim.record.refined",
          "netsim.record.cells", "netsim.digest.level", "netsim.digest.index",
          "netsim.digest.hash", "netsim.crc")


def _expected(frame: bytes) -> dict[str, list[int]]:
    pkt = decode_packet(frame)
    recs = pkt.records
    return {
        "netsim.flags": [frame[0] & 15], "netsim.version": [frame[0] >> 4],
        "netsim.sender_id": [pkt.sender_id], "netsim.seq": [pkt.seq],
        "netsim.pose_x_cm": [pkt.pose.x_cm], "netsim.pose_y_cm": [pkt.pose.y_cm],
        "netsim.pose_heading": [pkt.pose.heading], "netsim.record_count": [len(recs)],
        "netsim.record.tile_id": [r.tile_id for r in recs],
        "netsim.record.version": [r.version for r in recs],
        "netsim.record.enc": [record_encoding(r) for r in recs],
        "netsim.record.fine": [int(r.fine) for r in recs],
        "netsim.record.quadrant": [r.quadrant for r in recs],
        "netsim.record.refined": [int(r.refined) for r in recs],
        "netsim.record.cells": [bin(r.mask).count("1") for r in recs],
        "netsim.digest.level": [e.level for e in pkt.digest],
        "netsim.digest.index": [e.index for e in pkt.digest],
        "netsim.digest.hash": [e.hash for e in pkt.digest],
        "netsim.crc": [int.from_bytes(frame[-2:], "little")],
    }


@pytest.mark.skipif(shutil.which("tshark") is None,
                    reason="tshark is not installed (Debian: apt-get install tshark)")
@pytest.mark.parametrize("radio", RADIOS)
def test_tshark_with_the_dissector_decodes_what_decode_packet_decodes(tmp_path, radio, capsys):
    _, pcap = _run(tmp_path, radio, duration="3")
    capsys.readouterr()
    _, pkts = read_pcapng(pcap)
    cmd = ["tshark", "-n", "-X", f"lua_script:{LUA}", "-r", str(pcap), "-T", "fields",
           "-E", "separator=/t", "-E", "occurrence=a", "-E", "aggregator=,"]
    for f in FIELDS:
        cmd += ["-e", f]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert len(lines) == len(pkts)
    digests = 0
    for line, (_, data, _) in zip(lines, pkts, strict=True):
        cols = line.split("\t")
        got = {f: [int(v, 0) for v in c.split(",") if v] for f, c in zip(FIELDS, cols,
                                                                         strict=True)}
        want = _expected(unwrap(radio, data))
        assert got == want
        digests += bool(want["netsim.digest.level"])
    assert digests > 0  # the digest section was exercised too
