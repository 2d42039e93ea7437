"""CRC-16/CCITT-FALSE: the catalogue check value and agreement of both implementations."""

from hypothesis import given
from hypothesis import strategies as st
from netsim_protocol._generated import CRC_CHECK, CRC_INIT, CRC_POLY
from netsim_protocol.crc import TABLE, crc16, crc16_table


def _bitwise(data: bytes) -> int:
    # The textbook bit-at-a-time form, written independently of the table code.
    reg = 0xFFFF
    for byte in data:
        reg ^= byte << 8
        for _ in range(8):
            reg = ((reg << 1) ^ 0x1021) & 0xFFFF if reg & 0x8000 else (reg << 1) & 0xFFFF
    return reg


def test_check_value():
    assert crc16(b"123456789") == 0x29B1 == CRC_CHECK
    assert crc16_table(b"123456789") == 0x29B1


def test_parameters_are_ccitt_false():
    assert (CRC_POLY, CRC_INIT) == (0x1021, 0xFFFF)
    assert TABLE[1] == 0x1021 and len(TABLE) == 256


def test_empty_is_init():
    assert crc16(b"") == crc16_table(b"") == 0xFFFF


def test_other_catalogue_crcs_differ():
    # MCRF4XX and X-25 share the polynomial but reflect: a mix-up would show here.
    assert crc16(b"123456789") not in (0x6F91, 0x906E)


@given(st.binary(max_size=300))
def test_fast_table_and_bitwise_agree(data):
    assert crc16(data) == crc16_table(data) == _bitwise(data)


@given(st.binary(min_size=1, max_size=200), st.integers(0, 7), st.data())
def test_a_single_bit_flip_changes_the_crc(data, bit, pick):
    i = pick.draw(st.integers(0, len(data) - 1))
    flipped = data[:i] + bytes([data[i] ^ (1 << bit)]) + data[i + 1:]
    assert crc16(flipped) != crc16(data)
