"""netsim.errors.read_text_file: the one reader of the scenario TOML and the map YAML."""

import pytest

from netsim.errors import UsageError, read_text_file


def test_reads_utf8_text_with_its_newlines(tmp_path):
    f = tmp_path / "a.toml"
    f.write_bytes("x = 1\r\ny = \"é\"\r".encode())
    assert read_text_file(f, "scenario", "a UTF-8 TOML file") == "x = 1\r\ny = \"é\"\r"


def test_not_utf8_names_the_file_the_byte_and_what_is_allowed(tmp_path):
    f = tmp_path / "m.yaml"
    f.write_bytes(b"image: m.pgm\n\xc3(")
    with pytest.raises(UsageError) as exc:
        read_text_file(f, "the map YAML", "a ROS map_server .yaml file")
    assert str(exc.value) == (f"{f}: the map YAML is not UTF-8 text (byte 0xc3 at offset 13); "
                              "allowed a ROS map_server .yaml file")


def test_unreadable_names_the_file_and_the_reason(tmp_path):
    with pytest.raises(UsageError) as exc:
        read_text_file(tmp_path / "none.toml", "sweep file", "a UTF-8 TOML file")
    assert str(exc.value).startswith(f"{tmp_path / 'none.toml'}: cannot read sweep file (")
    with pytest.raises(UsageError, match="cannot read scenario"):
        read_text_file(tmp_path, "scenario", "a UTF-8 TOML file")  # a folder
