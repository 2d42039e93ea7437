"""Write a libFuzzer seed corpus from protocol/vectors (the vectors stay the only source).

Usage: make_corpus.py VECTORS_DIR OUT_DIR
decode/: one file per valid or invalid frame. merge/: length-prefixed frame sequences (the
merge fuzzer's input format): each valid frame alone, and all valid frames in a row.
auth_decode/: one file per authenticated frame of auth/auth_packets.json, and the plain ones.
digest/: length-prefixed frame bodies without their CRC (the digest fuzzer appends it): each
short valid frame, and each again with the DIGEST flag and a section of entries of the
fuzzer's 5 x 4 map (decision 0810), so the receive path's digest rules are reached at once.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def main() -> int:
    """Write the corpus directories; return the exit status."""
    vdir, out = Path(sys.argv[1]), Path(sys.argv[2])
    frames = []
    for name in ("valid_packets.json", "invalid_packets.json"):
        for e in json.loads((vdir / name).read_text()):
            frames.append((e["name"], bytes.fromhex(e["hex"])))
    (out / "decode").mkdir(parents=True, exist_ok=True)
    (out / "merge").mkdir(parents=True, exist_ok=True)
    chain = bytearray()
    for name, data in frames:
        (out / "decode" / name).write_bytes(data)
        if len(data) <= 255:
            (out / "merge" / name).write_bytes(bytes([len(data)]) + data)
            chain += bytes([len(data)]) + data
    (out / "merge" / "all_short_frames").write_bytes(bytes(chain))
    # auth_decode/: the authenticated frames (valid and invalid) of auth/auth_packets.json,
    # and the plain frames (the target also seals its input as a plain frame).
    (out / "auth_decode").mkdir(parents=True, exist_ok=True)
    for name, data in frames:
        (out / "auth_decode" / f"plain_{name}").write_bytes(data)
    for e in json.loads((vdir / "auth" / "auth_packets.json").read_text()):
        (out / "auth_decode" / e["name"]).write_bytes(bytes.fromhex(e["hex"]))
    # digest/: bodies without the CRC; entries (level, index, hash) of a 20-tile tree (R = 2).
    (out / "digest").mkdir(parents=True, exist_ok=True)
    entries = [(0, 3, 0x12345678), (0, 19, 0), (1, 0, 1), (1, 1, 0xDEADBEEF), (2, 0, 7)]
    section = bytes([len(entries)]) + b"".join(
        bytes([lv]) + i.to_bytes(2, "little") + h.to_bytes(4, "little") for lv, i, h in entries)
    chain = bytearray()
    for name, data in frames:
        body = data[:-2]
        with_digest = bytes([body[0] | 0x02]) + body[1:] + section if body else b""
        for tag, b in (("plain", body), ("digest", with_digest)):
            if b and len(b) <= 255:
                (out / "digest" / f"{tag}_{name}").write_bytes(bytes([len(b)]) + b)
                chain += bytes([len(b)]) + b
    (out / "digest" / "all_short_bodies").write_bytes(bytes(chain))
    return 0


if __name__ == "__main__":
    sys.exit(main())
