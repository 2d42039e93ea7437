"""The generated constants: no drift from the spec, values as the TOML says, clean C99."""

import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from netsim_protocol import _generated as g
from netsim_protocol import gen

ROOT = Path(__file__).resolve().parents[2]
SPEC_TEXT = (ROOT / "protocol" / "spec" / "protocol.toml").read_text()
SPEC = tomllib.loads(SPEC_TEXT)


def test_generated_files_match_the_spec():
    for path, text in gen.render_all().items():
        assert path.read_text() == text, f"{path.name} drifted: run python -m netsim_protocol.gen"


def test_check_mode_passes_on_the_repo():
    out = subprocess.run([sys.executable, "-m", "netsim_protocol.gen", "--check"], cwd=ROOT,
                         capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert out.returncode == 0, out.stderr


def test_check_mode_names_a_drifted_file(tmp_path, monkeypatch, capsys):
    py, c, lua = tmp_path / "_generated.py", tmp_path / "ns_spec.h", tmp_path / "netsim.lua"
    shutil.copy(gen.PY_PATH, py)
    shutil.copy(gen.C_PATH, c)
    shutil.copy(gen.LUA_PATH, lua)
    monkeypatch.setattr(gen, "LUA_PATH", lua)
    c.write_text(c.read_text().replace("#define NS_HEADER_BYTES 11", "#define NS_HEADER_BYTES 12"))
    monkeypatch.setattr(gen, "PY_PATH", py)
    monkeypatch.setattr(gen, "C_PATH", c)
    monkeypatch.setattr(gen, "ROOT", tmp_path)
    assert gen.main(["--check"]) == 1
    err = capsys.readouterr().err
    assert "ns_spec.h" in err and "_generated.py" not in err
    assert gen.main([]) == 0  # rewriting fixes it
    assert gen.main(["--check"]) == 0


def test_values_follow_the_toml():
    assert g.PROTOCOL_VERSION == SPEC["protocol"]["version"]
    assert g.LIMITS_MAX_FRAME_BYTES == SPEC["limits"]["max_frame_bytes"] == 1470
    assert g.VERSION_MAX_VALUE == SPEC["version"]["max_value"]
    assert g.CRC_POLY == SPEC["crc"]["poly"] == 0x1021
    assert g.CRC_REFIN is False and g.PROTOCOL_BYTE_ORDER == "little"
    assert g.GEOMETRY_CELL_SIZE_M == 0.02
    assert {k: getattr(g, f"ERR_{k.upper()}") for k in SPEC["errors"]} == SPEC["errors"]
    assert g.ERROR_CODES == SPEC["errors"]
    assert (g.ENC_FULL, g.ENC_RLE, g.ENC_MAJ) == (0, 1, 2)


def test_derived_sizes():
    assert (g.HEADER_BYTES, g.RECORD_HEADER_BYTES, g.CRC_BYTES, g.BLOCK_CELLS) == (11, 5, 2, 64)
    assert g.PACKET_OVERHEAD_BYTES == 13
    assert g.HEADER_SENDER_ID_OFFSET == 1 and g.HEADER_SENDER_ID_BITS == 16
    assert g.HEADER_SEQ_OFFSET == 3 and g.HEADER_RECORD_COUNT_OFFSET == 10
    assert (g.SENDER_ID_RESERVED, g.SENDER_ID_MAX) == (65535, 65534)
    assert (g.LIMITS_BUDGET_MIN_BYTES, g.AUTH_MIN_FRAME_BYTES) == (82, 27)
    assert (g.DIGEST_FLAG, g.DIGEST_FANOUT, g.DIGEST_MAX_LEVEL) == (2, 16, 4)
    assert (g.DIGEST_ENTRY_BYTES, g.DIGEST_MAX_ENTRIES) == (7, 255)
    assert (g.DIGEST_IMIN_TICKS, g.DIGEST_IMAX_TICKS, g.DIGEST_K) == (2, 128, 1)
    assert (g.DIGEST_ANSWER_BLOCKS_PER_TICK, g.DIGEST_ENTRIES_PER_TICK) == (4, 8)  # 0865
    assert g.DIGEST_HOT_TILES == 8
    assert g.DISSEMINATION_POLICIES == ("paper", "refresh", "digest")
    assert g.DISSEMINATION_DEFAULT == "digest"
    assert g.RECORD_META_OFFSET == 4
    assert (g.RECORD_META_ENC_SHIFT, g.RECORD_META_ENC_MASK) == (0, 0x03)
    assert (g.RECORD_META_FINE_SHIFT, g.RECORD_META_QUADRANT_SHIFT) == (2, 3)
    assert (g.RECORD_META_REFINED_MASK, g.RECORD_META_RESERVED_MASK) == (0x20, 0xC0)
    assert (g.HEADER_CONTROL_VERSION_SHIFT, g.HEADER_CONTROL_FLAGS_MASK) == (4, 0x0F)


def _spec_with(old, new):
    assert old in SPEC_TEXT
    text = SPEC_TEXT.replace(old, new, 1)
    return tomllib.loads(text), text


@pytest.mark.parametrize("old,new,needle", [
    ("max_value = 7681", "max_value = 7680", "max_value"),
    ("budget_min_bytes = 82", "budget_min_bytes = 81", "budget_min_bytes"),
    ("min_frame_bytes = 27", "min_frame_bytes = 26", "min_frame_bytes"),
    ("max_roster = 65535", "max_roster = 255", "max_roster"),
    ("max_level = 4", "max_level = 5", "max_level"),
    ("entry_bytes = 7", "entry_bytes = 6", "entry_bytes"),
    ("imax_ticks = 128", "imax_ticks = 100", "imax_ticks"),
    ("k = 1 ", "k = 0 ", "k must"),
    ('default = "digest"', 'default = "gossip"', "default"),
    ('policies = ["paper", "refresh", "digest"]', 'policies = ["paper", "paper"]', "policies"),
    ('name = "quadrant"\nbyte = "meta"\n', 'name = "quadrant"\n', "quadrant"),
    ("non_canonical = -6", "non_canonical = -5", "unique"),
    ("[encodings.MAJ]\nid = 2", "[encodings.MAJ]\nid = 3\n[encodings.X]\nid = 4", "enc"),
])
def test_inconsistent_spec_is_refused_naming_the_key(old, new, needle):
    spec, text = _spec_with(old, new)
    with pytest.raises(gen.SpecError, match=needle):
        gen.build_constants(spec, text)


def _compiler():
    for cc in ("clang-14", "clang", "gcc", "cc"):
        if shutil.which(cc):
            return cc
    pytest.skip("no C compiler")


def test_header_is_clean_c99_and_agrees_with_python(tmp_path):
    cc = _compiler()
    src = tmp_path / "probe.c"
    src.write_text(
        '#include "ns_spec.h"\n#include <stdio.h>\n'
        "int main(void) {\n"
        "    ns_err_t e = NS_ERR_OVERSIZE;\n"
        '    printf("%d %d %d %d %d %d %s\\n", NS_HEADER_BYTES, NS_RECORD_HEADER_BYTES,\n'
        "           NS_RECORD_META_QUADRANT_MASK, NS_CRC_POLY, (int)e, (int)NS_OK,\n"
        "           NS_CRC_NAME);\n"
        "    return 0;\n}\n")
    exe = tmp_path / "probe"
    build = subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror",
                            f"-I{gen.C_PATH.parent}", str(src), "-o", str(exe)],
                           capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["11", "5", str(0x18), str(0x1021), "-8", "0", "CRC-16/CCITT-FALSE"]


def test_header_includes_only_stdint_and_has_a_guard():
    text = gen.C_PATH.read_text()
    includes = [line for line in text.splitlines() if line.startswith("#include")]
    assert includes == ["#include <stdint.h>"]
    assert "#ifndef NS_SPEC_H" in text and text.rstrip().endswith("#endif /* NS_SPEC_H */")
    assert "do not edit" in text.splitlines()[0]
    assert "do not edit" in gen.PY_PATH.read_text().splitlines()[0]


def test_header_builds_freestanding_for_the_xtensa_target(tmp_path):
    # The firmware core builds without a C library; the header must need only <stdint.h>.
    cc = shutil.which("xtensa-lx106-elf-gcc")
    if cc is None:
        pytest.skip("xtensa-lx106-elf-gcc not installed")
    src = tmp_path / "use.c"
    src.write_text('#include "ns_spec.h"\n'
                   "int ns_probe(ns_err_t e) { return (int)e + NS_HEADER_BYTES; }\n")
    build = subprocess.run([cc, "-ffreestanding", "-std=c99", "-Wall", "-Wextra", "-pedantic",
                            "-Werror", f"-I{gen.C_PATH.parent}", "-c", str(src), "-o",
                            str(tmp_path / "use.o")], capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
