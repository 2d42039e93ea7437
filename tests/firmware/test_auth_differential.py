"""The C authenticated mode (firmware/src/ns_auth.c, ns_sha256.c) against netsim_protocol.auth.

The C core is compiled here into a small shared library (cffi ABI mode), so these tests do not
depend on the simulator's binding being rebuilt. Both stacks must write the same sealed bytes,
name the same reason for every frame (the vectors and mutated frames), and export the same
replay state; the C SHA-256 and HMAC must equal hashlib's.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import shutil
import subprocess
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from netsim_protocol._generated import ERROR_CODES
from netsim_protocol.auth import (
    TEST_KEY,
    AuthConfig,
    ReplayState,
    open_frame,
    seal_frame,
)
from netsim_protocol.codec import decode_packet, encode_packet
from netsim_protocol.errors import RemoteProtocolError
from netsim_protocol.records import DigestEntry, Packet, Pose, TileRecord, cells_rank

cffi = pytest.importorskip("cffi")
ROOT = Path(__file__).resolve().parents[2]
FW = ROOT / "firmware"
VECTORS = json.loads((ROOT / "protocol/vectors/auth/auth_packets.json").read_text())
CC = shutil.which("clang-14") or shutil.which("gcc") or shutil.which("cc")
REASON = {code: reason for reason, code in ERROR_CODES.items()}
ROSTER = (1, 2, 3, 7, 1000)
# The library below is built with the default NS_CFG_AUTH_MAX_ROSTER (ns_config.h); the cdef
# spells the structs out (ABI mode) with that size.
MAX_ROSTER = 256

CDEF = f"""
typedef int ns_err_t;
typedef struct {{ uint8_t key[16]; uint16_t ids[{MAX_ROSTER}]; uint32_t n; }} ns_auth_config_t;
typedef struct {{ uint16_t ids[{MAX_ROSTER}]; uint64_t next[{MAX_ROSTER}]; uint32_t n; }}
    ns_auth_replay_t;
ns_err_t ns_auth_config_init(ns_auth_config_t *cfg, const uint8_t *key, const uint16_t *ids,
                             size_t n);
ns_err_t ns_auth_replay_init(ns_auth_replay_t *rp, const ns_auth_config_t *cfg);
ns_err_t ns_auth_replay_accept(ns_auth_replay_t *rp, uint16_t sender, uint64_t counter);
ns_err_t ns_auth_replay_export(const ns_auth_replay_t *rp, uint8_t *out, size_t cap,
                               size_t *len);
ns_err_t ns_auth_seal(const ns_auth_config_t *cfg, uint64_t counter, const uint8_t *plain,
                      size_t plain_len, uint8_t *out, size_t cap, size_t *out_len);
ns_err_t ns_auth_open(const ns_auth_config_t *cfg, const ns_auth_replay_t *rp,
                      const uint8_t *buf, size_t len, uint8_t *plain, size_t cap,
                      size_t *plain_len, uint16_t *sender, uint64_t *counter);
ns_err_t ns_plaus_clip_frame(const uint8_t *buf, size_t len, uint8_t occ_cap,
                             uint8_t free_cap, uint8_t *out, size_t cap, size_t *out_len);
ns_err_t ns_sha256(const uint8_t *data, size_t len, uint8_t *out);
ns_err_t ns_hmac_sha256(const uint8_t *key, size_t key_len, const uint8_t *msg,
                        size_t msg_len, uint8_t *out);
"""


@pytest.fixture(scope="module")
def c(tmp_path_factory):
    if CC is None:
        pytest.skip("no C compiler")
    out = tmp_path_factory.mktemp("authlib") / "libnsauth.so"
    sources = sorted(str(p) for p in (FW / "src").glob("*.c")) + [
        str(FW / "port/host/ns_port_host.c")]
    subprocess.run([CC, "-std=c99", "-O1", "-shared", "-fPIC", "-o", str(out),
                    f"-DNS_CFG_AUTH_MAX_ROSTER={MAX_ROSTER}",
                    f"-I{FW / 'include'}", f"-I{FW / 'src'}", f"-I{FW / 'port/host'}",
                    *sources], check=True, capture_output=True)
    ffi = cffi.FFI()
    ffi.cdef(CDEF)
    return ffi, ffi.dlopen(str(out))


class CAuth:
    """The C functions behind the same shapes as netsim_protocol.auth."""

    def __init__(self, c, key: bytes, roster: tuple[int, ...]) -> None:
        self.ffi, self.lib = c
        self.cfg = self.ffi.new("ns_auth_config_t *")
        ids = self.ffi.new("uint16_t[]", list(roster) or [0])
        assert self.lib.ns_auth_config_init(self.cfg, key, ids, len(roster)) == 0
        self.rp = self.ffi.new("ns_auth_replay_t *")
        assert self.lib.ns_auth_replay_init(self.rp, self.cfg) == 0

    def accept(self, sender: int, counter: int) -> None:
        assert self.lib.ns_auth_replay_accept(self.rp, sender, counter) == 0

    def seal(self, plain: bytes, counter: int) -> bytes | str:
        out = self.ffi.new("uint8_t[1470]")
        n = self.ffi.new("size_t *")
        err = self.lib.ns_auth_seal(self.cfg, counter, plain, len(plain), out, 1470, n)
        return REASON[err] if err else bytes(self.ffi.buffer(out, n[0]))

    def open(self, frame: bytes) -> tuple[str, bytes, int, int]:
        plain = self.ffi.new("uint8_t[1470]")
        n = self.ffi.new("size_t *")
        who = self.ffi.new("uint16_t *")
        ctr = self.ffi.new("uint64_t *")
        err = self.lib.ns_auth_open(self.cfg, self.rp, frame, len(frame), plain, 1470, n, who,
                                    ctr)
        if err:
            return REASON[err], b"", 0, 0
        return "ok", bytes(self.ffi.buffer(plain, n[0])), who[0], ctr[0]

    def export(self) -> bytes:
        cap = MAX_ROSTER * 8
        out = self.ffi.new(f"uint8_t[{cap}]")
        n = self.ffi.new("size_t *")
        assert self.lib.ns_auth_replay_export(self.rp, out, cap, n) == 0
        return bytes(self.ffi.buffer(out, n[0]))


def py_open(cfg: AuthConfig, replay: ReplayState, frame: bytes) -> tuple[str, bytes, int, int]:
    try:
        o = open_frame(frame, cfg.key, cfg.roster_set(), replay)
        decode_packet(o.plain)
    except RemoteProtocolError as err:
        return err.reason, b"", 0, 0
    return "ok", o.plain, o.sender, o.counter


@pytest.mark.parametrize("case", VECTORS, ids=[v["name"] for v in VECTORS])
def test_vectors_same_reason_in_both_stacks(c, case):
    key = bytes.fromhex(case["key"])
    cfg = AuthConfig(key, tuple(case["roster"]))
    cside = CAuth(c, key, tuple(case["roster"]))
    replay = ReplayState(case["roster"])
    for sender, counter in case["replay"]:
        replay.accept(sender, counter)
        cside.accept(sender, counter)
    frame = bytes.fromhex(case["hex"])
    want = case["error"] or "ok"
    py = py_open(cfg, replay, frame)
    assert py[0] == want
    assert cside.open(frame) == py
    if case["error"] is None:
        assert py[1].hex() == case["plain"] and py[3] == case["counter"]
        # The vector's frame is exactly what both sealers write.
        assert seal_frame(py[1], key, py[3]) == frame == cside.seal(py[1], py[3])


RECORD = st.builds(
    lambda tile, cells: TileRecord(tile, cells_rank(cells), False, 0, False,
                                   (1 << len(cells)) - 1, cells),
    st.integers(0, 19), st.binary(min_size=1, max_size=40))
DIGEST = st.lists(st.tuples(st.integers(0, 2), st.integers(0, 40)), unique=True,
                  max_size=4).map(lambda keys: tuple(DigestEntry(lv, ix, (lv * 77 + ix) << 9)
                                                     for lv, ix in sorted(keys)))
PLAIN = st.builds(
    lambda sender, seq, x, recs, digest: encode_packet(
        Packet(sender, seq, Pose(x, -x, 3), tuple(recs), digest=digest)),
    st.sampled_from((1, 2, 3, 7, 9, 1000, 0x0107)), st.integers(0, 65535),
    st.integers(-300, 300), st.lists(RECORD, max_size=3), DIGEST)
COUNTER = st.integers(0, (1 << 48) - 1)


@settings(max_examples=150, deadline=None)
@given(plain=PLAIN, counter=COUNTER)
def test_seal_is_byte_identical(c, plain, counter):
    cside = CAuth(c, TEST_KEY, ROSTER)
    assert cside.seal(plain, counter) == seal_frame(plain, TEST_KEY, counter)


@settings(max_examples=300, deadline=None)
@given(plain=PLAIN, counter=COUNTER, last=st.none() | COUNTER,
       edits=st.lists(st.tuples(st.integers(0, 200), st.integers(0, 255)), max_size=3),
       cut=st.integers(0, 20), fix_crc=st.booleans())
def test_mutated_frames_same_reason(c, plain, counter, last, edits, cut, fix_crc):
    from netsim_protocol.crc import crc16

    frame = bytearray(seal_frame(plain, TEST_KEY, counter))
    for pos, val in edits:
        if pos < len(frame):
            frame[pos] = val
    if cut:
        del frame[-cut:]
    if fix_crc and len(frame) >= 2:
        frame[-2:] = crc16(bytes(frame[:-2])).to_bytes(2, "little")
    cfg = AuthConfig(TEST_KEY, ROSTER)
    cside = CAuth(c, TEST_KEY, ROSTER)
    replay = ReplayState(ROSTER)
    sender = plain[1] | plain[2] << 8
    if last is not None and sender in ROSTER:
        replay.accept(sender, last)
        cside.accept(sender, last)
    assert cside.open(bytes(frame)) == py_open(cfg, replay, bytes(frame))


@settings(max_examples=200, deadline=None)
@given(plain=PLAIN, occ_cap=st.integers(0, 15), free_cap=st.integers(0, 15),
       flip=st.none() | st.integers(0, 150))
def test_plausibility_clip_is_byte_identical(c, plain, occ_cap, free_cap, flip):
    from netsim_protocol.plausibility import clip_frame

    ffi, lib = c
    frame = bytearray(plain)
    if flip is not None and flip < len(frame):
        frame[flip] ^= 0x10  # mostly a CRC fault; the C twin names it, Python passes it on
    out = ffi.new("uint8_t[1470]")
    n = ffi.new("size_t *")
    err = lib.ns_plaus_clip_frame(bytes(frame), len(frame), occ_cap, free_cap, out, 1470, n)
    want = clip_frame(bytes(frame), occ_cap, free_cap)
    if err == 0:
        assert bytes(ffi.buffer(out, n[0])) == want
    else:
        assert want == bytes(frame)  # invalid: Python leaves it for the node to count
        with pytest.raises(RemoteProtocolError) as info:
            decode_packet(bytes(frame))
        assert info.value.reason == REASON[err]


@settings(max_examples=100, deadline=None)
@given(roster=st.lists(st.integers(0, 65534), unique=True, min_size=1, max_size=30),
       accepts=st.lists(st.tuples(st.integers(0, 29), COUNTER), max_size=20))
def test_replay_state_exports_the_same_bytes(c, roster, accepts):
    cside = CAuth(c, TEST_KEY, tuple(roster))
    replay = ReplayState(roster)
    for k, counter in accepts:
        sender = roster[k % len(roster)]
        replay.accept(sender, counter)
        cside.accept(sender, counter)
    assert cside.export() == replay.export_bytes()
    assert ReplayState.import_bytes(cside.export()).export_bytes() == replay.export_bytes()
    assert ReplayState.import_bytes(cside.export(), roster).roster == tuple(sorted(roster))


@settings(max_examples=200, deadline=None)
@given(key=st.binary(max_size=200), msg=st.binary(max_size=300))
def test_sha256_and_hmac_match_hashlib(c, key, msg):
    ffi, lib = c
    out = ffi.new("uint8_t[32]")
    assert lib.ns_sha256(msg, len(msg), out) == 0
    assert bytes(ffi.buffer(out, 32)) == hashlib.sha256(msg).digest()
    assert lib.ns_hmac_sha256(key, len(key), msg, len(msg), out) == 0
    assert bytes(ffi.buffer(out, 32)) == hmac.new(key, msg, hashlib.sha256).digest()
