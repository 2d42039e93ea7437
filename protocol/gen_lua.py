"""Generate the Wireshark Lua dissector `protocol/wireshark/netsim.lua` from the wire spec.

Called by `netsim_protocol.gen` (so `python -m netsim_protocol.gen --check` fails when the
dissector has drifted from protocol/spec/protocol.toml). Every offset, width, mask, flag and
size in the Lua comes from the spec's [[header]] and [[record]] layouts and its [protocol],
[auth], [digest], [crc] and [encodings] sections; the per-encoding body lengths follow the
encodings' definitions (FULL 64 cells; RLE u8 pairs, (skip, take) pairs, then sum(take) cells;
MAJ u8 majority, 8-byte bitmap, one byte per exception).

The dissector is a postdissector: it finds the netsim frame inside the link-layer framings
`netsim run --pcap` writes (netsim/reports/pcap.py: ESP-NOW vendor-specific action frames,
802.15.4 data frames, BLE extended advertising) and decodes the header, every record, the
digest section, the auth trailer and the CRC. Decision 0850.
"""

# The Lua lines are kept whole, as they appear in the generated file.
# ruff: noqa: E501

from __future__ import annotations

from typing import Any

LUA_REL = "protocol/wireshark/netsim.lua"


def _lua_str(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def render_lua(spec: dict[str, Any], layout: Any, banner: str) -> str:
    """Return the dissector's text; `layout` is gen._layout (fields with bit offsets)."""
    header = layout(spec, "header")
    record = layout(spec, "record")
    # the fields are contiguous: the last one's end is the layout's size
    header_bytes = (header[-1].bit_offset + header[-1].bits) // 8
    record_header_bytes = (record[-1].bit_offset + record[-1].bits) // 8
    auth, digest, crc = spec["auth"], spec["digest"], spec["crc"]
    enc = {name: int(v["id"]) for name, v in spec["encodings"].items()}
    side = int(spec["geometry"]["tile_side_cells"])
    block_cells = side * side
    crc_bytes = int(crc["width"]) // 8
    out: list[str] = [
        f"-- {banner}",
        f"-- Wireshark dissector for the netsim wire protocol v{spec['protocol']['version']}.",
        "-- Use: wireshark -X lua_script:protocol/wireshark/netsim.lua run.pcapng",
        "-- (or copy it to your personal Lua plugins folder). Works with Lua 5.2 to 5.4.",
        "",
        "local p = Proto(\"netsim\", \"netsim swarm-mapping protocol\")",
        f"local WIRE_VERSION = {spec['protocol']['version']}",
        f"local HEADER_BYTES = {header_bytes}",
        f"local RECORD_HEADER_BYTES = {record_header_bytes}",
        f"local CRC_BYTES = {crc_bytes}",
        f"local BLOCK_CELLS = {block_cells}",
        f"local FLAG_AUTH = {int(auth['flag'])}",
        f"local FLAG_DIGEST = {int(digest['flag'])}",
        f"local AUTH_COUNTER_BYTES = {int(auth['counter_bytes'])}",
        f"local AUTH_TAG_BYTES = {int(auth['tag_bytes'])}",
        f"local DIGEST_COUNT_BYTES = {int(digest['count_bytes'])}",
        f"local DIGEST_ENTRY_BYTES = {int(digest['entry_bytes'])}",
        f"local ENC_FULL, ENC_RLE, ENC_MAJ = {enc['FULL']}, {enc['RLE']}, {enc['MAJ']}",
        "",
        "-- bit fields without bit operators (Lua 5.2 has none built in)",
        "local function bits(v, shift, n) return math.floor(v / 2 ^ shift) % 2 ^ n end",
        "local function popcount(v) local c = 0 while v > 0 do c = c + v % 2 v = math.floor(v / 2) end return c end",
        "",
        "local F = {}",
    ]
    order: list[str] = []

    def field(key: str, line: str) -> None:
        out.append(f"F.{key} = {line}")
        order.append(key)

    def add_layout(prefix: str, fields: list[Any]) -> None:
        for f in fields:
            key = f"{prefix}{f.name}"
            abbrev = f"netsim.{prefix.replace('_', '.')}{f.name}"
            if f.byte is None:
                kind = ("int" if f.signed else "uint") + str(f.bits)
                field(key, f"ProtoField.{kind}({_lua_str(abbrev)}, {_lua_str(f.name)}, "
                           f"base.DEC, nil, nil, {_lua_str(f.doc)})")
            else:
                mask = ((1 << f.bits) - 1) << (f.bit_offset % 8)
                vals = ""
                if prefix == "record_" and f.name == "enc":
                    vals = "{" + ", ".join(f"[{i}] = {_lua_str(n)}" for n, i in enc.items()) + "}"
                field(key, f"ProtoField.uint8({_lua_str(abbrev)}, {_lua_str(f.name)}, "
                           f"base.DEC, {vals or 'nil'}, 0x{mask:02x}, {_lua_str(f.doc)})")

    add_layout("", header)
    add_layout("record_", record)
    field("record_body", 'ProtoField.bytes("netsim.record.body", "body", base.NONE, '
                         '"the encoded cells (see [encodings])")')
    field("record_cells", 'ProtoField.uint8("netsim.record.cells", "cells covered")')
    field("digest_count", 'ProtoField.uint8("netsim.digest.count", "entry_count")')
    field("digest_level", 'ProtoField.uint8("netsim.digest.level", "level")')
    field("digest_index", 'ProtoField.uint16("netsim.digest.index", "index")')
    field("digest_hash", 'ProtoField.uint32("netsim.digest.hash", "hash", base.HEX)')
    field("auth_counter", 'ProtoField.uint64("netsim.auth.counter", "counter")')
    field("auth_tag", 'ProtoField.bytes("netsim.auth.tag", "tag")')
    field("crc", f'ProtoField.uint16("netsim.crc", "crc", base.HEX, nil, nil, '
                 f'{_lua_str(str(crc["name"]) + ", little-endian, over every byte before it")})')
    out.append("p.fields = {" + ", ".join(f"F.{k}" for k in order) + "}")
    out.append("")
    out.append("local function add_layout_field(t, f, r) if r:len() > 1 then t:add_le(f, r) else t:add(f, r) end end")
    out.append("")
    out.append("local function dissect_frame(buf, pinfo, root)")
    out.append('  local t = root:add(p, buf(), "netsim frame")')
    out.append("  local n = buf:len()")
    for f in header:
        off, width = f.bit_offset // 8, max(1, f.bits // 8)
        out.append(f"  add_layout_field(t, F.{f.name}, buf({off}, {width}))")
    flags = next(f for f in header if f.name == "flags")
    count = next(f for f in header if f.name == "record_count")
    sender = next(f for f in header if f.name == "sender_id")
    out += [
        f"  local flags = bits(buf({flags.bit_offset // 8}, 1):uint(), {flags.bit_offset % 8}, {flags.bits})",
        f"  local count = buf({count.bit_offset // 8}, 1):uint()",
        f"  local sender = buf({sender.bit_offset // 8}, 2):le_uint()",
        '  pinfo.cols.protocol = "netsim"',
        '  pinfo.cols.info = string.format("netsim robot %d, %d records%s%s", sender, count, '
        'bits(flags, 1, 1) == 1 and ", digest" or "", bits(flags, 0, 1) == 1 and ", auth" or "")',
        "  local off = HEADER_BYTES",
        "  for i = 1, count do",
    ]
    meta = next(f for f in record if f.name == "enc")
    meta_off = meta.bit_offset // 8
    out += [
        f"    local meta = buf(off + {meta_off}, 1):uint()",
        f"    local enc = bits(meta, {meta.bit_offset % 8}, {meta.bits})",
        "    local b = off + RECORD_HEADER_BYTES",
        "    local body, cells",
        "    if enc == ENC_FULL then body, cells = BLOCK_CELLS, BLOCK_CELLS",
        "    elseif enc == ENC_RLE then",
        "      local pairs_n = buf(b, 1):uint()",
        "      cells = 0",
        "      for j = 0, pairs_n - 1 do cells = cells + buf(b + 2 + 2 * j, 1):uint() end",
        "      body = 1 + 2 * pairs_n + cells",
        "    elseif enc == ENC_MAJ then",
        "      local exceptions = 0",
        "      for j = 1, 8 do exceptions = exceptions + popcount(buf(b + j, 1):uint()) end",
        "      body, cells = 1 + 8 + exceptions, BLOCK_CELLS",
        "    else",
        '      t:add_expert_info(PI_MALFORMED, PI_ERROR, "record encoding 3 is invalid")',
        "      return",
        "    end",
        "    local rt = t:add(p, buf(off, RECORD_HEADER_BYTES + body), string.format(\"record %d\", i - 1))",
    ]
    for f in record:
        off, width = f.bit_offset // 8, max(1, f.bits // 8)
        out.append(f"    add_layout_field(rt, F.record_{f.name}, buf(off + {off}, {width}))")
    out += [
        "    rt:add(F.record_body, buf(b, body))",
        "    rt:add(F.record_cells, buf(b, body), cells)",
        "    off = b + body",
        "  end",
        "  if bits(flags, " + str(int(digest["flag"]).bit_length() - 1) + ", 1) == 1 then",
        "    local entries = buf(off, DIGEST_COUNT_BYTES):uint()",
        '    local dt = t:add(p, buf(off, DIGEST_COUNT_BYTES + entries * DIGEST_ENTRY_BYTES), "digest")',
        "    dt:add(F.digest_count, buf(off, DIGEST_COUNT_BYTES))",
        "    off = off + DIGEST_COUNT_BYTES",
        "    for i = 1, entries do",
        "      dt:add(F.digest_level, buf(off, 1))",
        "      dt:add_le(F.digest_index, buf(off + 1, 2))",
        "      dt:add_le(F.digest_hash, buf(off + 3, 4))",
        "      off = off + DIGEST_ENTRY_BYTES",
        "    end",
        "  end",
        "  if bits(flags, " + str(int(auth["flag"]).bit_length() - 1) + ", 1) == 1 then",
        '    local at = t:add(p, buf(off, AUTH_COUNTER_BYTES + AUTH_TAG_BYTES), "auth trailer")',
        "    local r = buf(off, AUTH_COUNTER_BYTES)",
        "    at:add(F.auth_counter, r, r:le_uint64())",
        "    at:add(F.auth_tag, buf(off + AUTH_COUNTER_BYTES, AUTH_TAG_BYTES))",
        "    off = off + AUTH_COUNTER_BYTES + AUTH_TAG_BYTES",
        "  end",
        "  if off ~= n - CRC_BYTES then",
        '    t:add_expert_info(PI_MALFORMED, PI_WARN, string.format("%d bytes before the CRC are not part of the layout", n - CRC_BYTES - off))',
        "  end",
        "  t:add_le(F.crc, buf(n - CRC_BYTES, CRC_BYTES))",
        "end",
        "",
        "-- Find the netsim frame in the framings netsim/reports/pcap.py writes.",
        "local function netsim_payload(tvb)",
        "  local n = tvb:len()",
        "  -- ESP-NOW: 802.11 action frame (0xd0), category 127, Espressif OUI 18:fe:34; vendor",
        "  -- elements (221, OUI, type 4, version 1) carry the frame, split when longer than 250 B",
        "  if n > 32 and tvb(0, 1):uint() == 0xd0 and tvb(24, 1):uint() == 127 and tvb(25, 3):uint() == 0x18fe34 then",
        "    local data = ByteArray.new()",
        "    local off = 32",
        "    while off + 2 <= n do",
        "      local id, len = tvb(off, 1):uint(), tvb(off + 1, 1):uint()",
        "      if id == 221 and len >= 5 and tvb(off + 2, 3):uint() == 0x18fe34 and tvb(off + 5, 1):uint() == 4 then",
        "        if len > 5 then data:append(tvb(off + 7, len - 5):bytes()) end",
        "      end",
        "      off = off + 2 + len",
        "    end",
        '    if data:len() > 0 then return data:tvb("netsim frame") end',
        "    return nil",
        "  end",
        "  -- 802.15.4 data frame, PAN id compression, short addresses (fcf 0x8841), no FCS",
        "  if n > 9 and tvb(0, 2):le_uint() == 0x8841 then return tvb(9):tvb() end",
        "  -- BLE advertising PDU type 7 with AdvA, one manufacturer-specific AD (company 0xffff)",
        "  if n > 12 and tvb(0, 4):le_uint() == 0x8e89bed6 and tvb(4, 1):uint() % 16 == 7 then",
        "    local ad = 7 + tvb(6, 1):uint() % 64",
        "    if ad + 4 <= n - 3 and tvb(ad + 1, 1):uint() == 0xff and tvb(ad + 2, 2):le_uint() == 0xffff then",
        "      return tvb(ad + 4, tvb(ad, 1):uint() - 3):tvb()",
        "    end",
        "  end",
        "  return nil",
        "end",
        "",
        "function p.dissector(tvb, pinfo, tree)",
        "  local payload = netsim_payload(tvb)",
        "  if payload ~= nil then dissect_frame(payload, pinfo, tree) end",
        "end",
        "",
        "register_postdissector(p)",
        "",
    ]
    return "\n".join(out)
