"""Write a libFuzzer seed corpus from protocol/vectors (the vectors stay the only source).

Usage: make_corpus.py VECTORS_DIR OUT_DIR
decode/: one file per valid or invalid frame. merge/: length-prefixed frame sequences (the
merge fuzzer's input format): each valid frame alone, and all valid frames in a row.
auth_decode/: one file per authenticated frame of auth/auth_packets.json, and the plain ones.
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
    return 0


if __name__ == "__main__":
    sys.exit(main())
