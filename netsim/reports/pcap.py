"""A run's radio frames as pcapng, in each radio's real link-layer framing, for Wireshark.

`netsim run --pcap FILE` writes one Enhanced Packet Block per frame that went on air, stamped
with its on-air start in simulated time from 0 (microsecond resolution), and one packet comment
per station that got energy from it: its outcome (delivered, collided, ...) and RSSI. The
netsim frame (protocol/spec/protocol.toml) sits inside the framing its radio really uses:

- ESP-NOW (espnow-v1, espnow-v2): an 802.11 management frame of subtype Action (frame
  control 0xd0), to the broadcast address, category 127 "vendor specific", Espressif's OUI
  18:fe:34 and four random bytes, then a vendor-specific element (id 221, OUI 18:fe:34, type 4,
  version 1) whose body is the netsim frame (LINKTYPE_IEEE802_11, 105; no FCS). A frame longer
  than 250 bytes (ESP-NOW v2) is split over consecutive such elements, 250 bytes each, an
  approximation: Espressif does not document v2's long-frame layout.
- IEEE 802.15.4 (ieee802154): a data frame with PAN id compression, short destination 0xffff
  and short source = the robot id, PAN id 0x4e53 (LINKTYPE_IEEE802_15_4_NOFCS, 230).
- BLE extended advertising (ble-ext-adv): a link-layer PDU of type ADV_EXT_IND/AUX_ADV_IND
  (0b0111) on the advertising access address 0x8e89bed6, extended header with AdvA (the
  robot's static address), AdvData one manufacturer-specific AD structure (company 0xffff, the
  id reserved for tests) whose data is the netsim frame; CRC-24 over the PDU
  (LINKTYPE_BLUETOOTH_LE_LL, 251).

`protocol/wireshark/netsim.lua` (generated from the spec by `python -m netsim_protocol.gen`)
finds the netsim frame inside these framings and decodes it. Decision 0850.
"""

from __future__ import annotations

import struct
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from netsim.errors import UsageError

LINKTYPE_IEEE802_11 = 105
LINKTYPE_IEEE802_15_4_NOFCS = 230
LINKTYPE_BLUETOOTH_LE_LL = 251

ESPRESSIF_OUI = b"\x18\xfe\x34"
ESPNOW_ELEMENT_BYTES = 250  # an element's body: OUI 3 + type 1 + version 1 + 250 <= 255
PAN_ID = 0x4E53  # "NS"
BLE_ADV_ACCESS_ADDRESS = 0x8E89BED6
BLE_COMPANY_TEST = 0xFFFF

#: radio profile name -> (link type, framing kind)
LINK_TYPES: dict[str, tuple[int, str]] = {
    "espnow-v1": (LINKTYPE_IEEE802_11, "espnow"),
    "espnow-v2": (LINKTYPE_IEEE802_11, "espnow"),
    "ieee802154": (LINKTYPE_IEEE802_15_4_NOFCS, "ieee802154"),
    "ble-ext-adv": (LINKTYPE_BLUETOOTH_LE_LL, "ble"),
}


def robot_mac(sender: int) -> bytes:
    """Return a locally administered unicast MAC address for a robot id: 02:4e:53:00:HH:LL."""
    return bytes([0x02, 0x4E, 0x53, 0x00, (sender >> 8) & 0xFF, sender & 0xFF])


def espnow_frame(sender: int, seq: int, payload: bytes) -> bytes:
    """Wrap a netsim frame as an ESP-NOW 802.11 vendor-specific action frame (no FCS)."""
    header = struct.pack("<BBH", 0xD0, 0x00, 0) + b"\xff" * 6 + robot_mac(sender) + b"\xff" * 6
    header += struct.pack("<H", (seq & 0x0FFF) << 4)
    body = bytes([127]) + ESPRESSIF_OUI + struct.pack("<I", seq & 0xFFFFFFFF)
    for i in range(0, max(len(payload), 1), ESPNOW_ELEMENT_BYTES):
        chunk = payload[i:i + ESPNOW_ELEMENT_BYTES]
        body += bytes([221, 5 + len(chunk)]) + ESPRESSIF_OUI + bytes([4, 1]) + chunk
    return header + body


def ieee802154_frame(sender: int, seq: int, payload: bytes) -> bytes:
    """Wrap a netsim frame as an 802.15.4 data frame (no FCS)."""
    # frame type data (1), PAN id compression (bit 6), dst and src short (mode 2), version 0
    fcf = 0x0001 | 1 << 6 | 2 << 10 | 2 << 14
    return struct.pack("<HBHHH", fcf, seq & 0xFF, PAN_ID, 0xFFFF, sender & 0xFFFF) + payload


def ble_crc24(pdu: bytes, init: int = 0x555555) -> bytes:
    """Return the BLE link-layer CRC-24 (polynomial 0x65b) over a PDU, in air order."""
    # The LFSR of the Core spec (Vol 6 Part B 3.1.1), fed LSB first; position 0 of the
    # register goes on air first, so the 24 output bits are reversed into three bytes.
    state = 0
    for i in range(24):  # the spec's register holds the init value bit-reversed
        state |= ((init >> i) & 1) << (23 - i)
    for byte in pdu:
        for i in range(8):
            bit = (byte >> i) & 1
            fb = (state & 1) ^ bit
            state >>= 1
            if fb:
                state ^= 0xDA6000  # 0x65b reversed into the 24-bit register
    return bytes([state & 0xFF, (state >> 8) & 0xFF, (state >> 16) & 0xFF])


def ble_frame(sender: int, seq: int, payload: bytes) -> bytes:
    """Wrap a netsim frame as a BLE extended-advertising PDU (AdvA, one AD structure)."""
    ad = bytes([3 + len(payload), 0xFF]) + struct.pack("<H", BLE_COMPANY_TEST) + payload
    adv_a = robot_mac(sender)[::-1]  # BLE addresses are little-endian on air
    ext_header = bytes([0x01]) + adv_a  # flags: AdvA present
    body = bytes([len(ext_header) & 0x3F]) + ext_header + ad  # AdvMode 0: non-connectable
    if len(body) > 255:
        raise UsageError(f"--pcap: a {len(payload)}-byte frame does not fit one BLE PDU")
    pdu = bytes([0x07, len(body)]) + body
    return struct.pack("<I", BLE_ADV_ACCESS_ADDRESS) + pdu + ble_crc24(pdu)


_FRAMERS = {"espnow": espnow_frame, "ieee802154": ieee802154_frame, "ble": ble_frame}


def link_frame(radio: str, sender: int, seq: int, payload: bytes) -> bytes:
    """Wrap a netsim frame in `radio`'s link-layer framing (see the module docstring)."""
    try:
        _, kind = LINK_TYPES[radio]
    except KeyError:
        raise UsageError(f"--pcap: no framing for radio {radio!r}; allowed "
                         f"{', '.join(LINK_TYPES)}") from None
    return _FRAMERS[kind](sender, seq, payload)


# ---- pcapng -----------------------------------------------------------------------------------
def _block(block_type: int, body: bytes) -> bytes:
    body += b"\x00" * (-len(body) % 4)
    n = 12 + len(body)
    return struct.pack("<II", block_type, n) + body + struct.pack("<I", n)


def _options(options: Iterable[tuple[int, bytes]]) -> bytes:
    out = b""
    for code, value in options:
        out += struct.pack("<HH", code, len(value)) + value + b"\x00" * (-len(value) % 4)
    return out + (struct.pack("<HH", 0, 0) if out else b"")


def pcapng_bytes(link_type: int, packets: Sequence[tuple[int, bytes, Sequence[str]]],
                 comment: str = "") -> bytes:
    """Return a pcapng file: one interface, one EPB per (time_us, bytes, comments)."""
    shb_opts = _options([(1, comment.encode())] if comment else [])
    out = _block(0x0A0D0D0A, struct.pack("<IHHq", 0x1A2B3C4D, 1, 0, -1) + shb_opts)
    # if_tsresol (9) = 6: microseconds, the engine's clock
    out += _block(1, struct.pack("<HHI", link_type, 0, 0) + _options([(9, bytes([6]))]))
    for t_us, data, comments in packets:
        head = struct.pack("<IIIII", 0, (t_us >> 32) & 0xFFFFFFFF, t_us & 0xFFFFFFFF,
                           len(data), len(data))
        pad = b"\x00" * (-len(data) % 4)
        out += _block(6, head + data + pad + _options((1, c.encode()) for c in comments))
    return out


def write_pcap(path: Path, radio: str, packets: Any, receptions: Any,
               payloads: Sequence[bytes], comment: str = "") -> int:
    """Write the frames that went on air as pcapng; return how many were written.

    Args:
        path: the output file (written whole, then renamed into place).
        radio: the radio profile name (decides the framing and link type).
        packets: the run's frames table (netsim.engine.trace), in frame-id order.
        receptions: the run's receptions table (one row per frame and station reached).
        payloads: the netsim frame bytes by frame id (`RunResult.frames`).
        comment: the section's comment (what run this is).
    """
    link_type, _ = LINK_TYPES.get(radio, (None, None))
    if link_type is None:
        raise UsageError(f"--pcap: no framing for radio {radio!r}; allowed {', '.join(LINK_TYPES)}")
    by_frame: dict[int, list[str]] = {}
    if len(receptions):
        for fid, rx, outcome, rssi in zip(receptions["frame_id"], receptions["receiver"],
                                          receptions["outcome"], receptions["rssi_dbm"],
                                          strict=True):
            by_frame.setdefault(int(fid), []).append(
                f"rx robot {int(rx)}: {outcome} ({float(rssi):.1f} dBm)")
    seq_of: dict[int, int] = {}
    rows = []
    on_air = packets[packets["start_us"] >= 0].sort_values(["start_us", "frame_id"])
    for fid, sender, start_us in zip(on_air["frame_id"], on_air["sender"], on_air["start_us"],
                                     strict=True):
        fid, sender = int(fid), int(sender)
        seq = seq_of.get(sender, 0)
        seq_of[sender] = seq + 1
        data = link_frame(radio, sender, seq, payloads[fid])
        rows.append((int(start_us), data,
                     [f"netsim frame {fid} from robot {sender}", *by_frame.get(fid, [])]))
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_bytes(pcapng_bytes(link_type, rows, comment))
    tmp.replace(path)
    return len(rows)
