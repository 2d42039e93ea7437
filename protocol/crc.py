"""The frame check sequence: CRC-16/CCITT-FALSE, parameters from the generated constants.

`crc16_table` is the reference: a byte-wise table-driven CRC built from the spec's
parameters (width, poly, init, refin, refout, xorout). `crc16` is what the codec calls on
every frame; when the spec's parameters are CCITT-FALSE (they are in v1) it uses
`binascii.crc_hqx`, the same CRC computed in C by the standard library, about 18 times
faster than the Python loop (0.42 us against 7.8 us for 110 bytes). A test keeps the two
equal on arbitrary data.
"""

from __future__ import annotations

import binascii

from netsim_protocol._generated import (
    CRC_INIT,
    CRC_POLY,
    CRC_REFIN,
    CRC_REFOUT,
    CRC_WIDTH,
    CRC_XOROUT,
)

_TOP = 1 << (CRC_WIDTH - 1)
_MASK = (1 << CRC_WIDTH) - 1


def _reflect(value: int, bits: int) -> int:
    out = 0
    for _ in range(bits):
        out = (out << 1) | (value & 1)
        value >>= 1
    return out


def _make_table() -> tuple[int, ...]:
    # MSB-first table; reflected parameter sets are handled by reflecting input and output.
    table = []
    for byte in range(256):
        reg = byte << (CRC_WIDTH - 8)
        for _ in range(8):
            reg = ((reg << 1) ^ CRC_POLY) if reg & _TOP else (reg << 1)
        table.append(reg & _MASK)
    return tuple(table)


TABLE: tuple[int, ...] = _make_table()
_REFLECT8 = bytes(_reflect(b, 8) for b in range(256))
_SHIFT = CRC_WIDTH - 8


def crc16_table(data: bytes) -> int:
    """Return the CRC of `data` with the spec's parameters, by the byte-wise table method."""
    if CRC_REFIN:
        data = bytes(data).translate(_REFLECT8)
    reg = CRC_INIT
    for byte in data:
        reg = ((reg << 8) & _MASK) ^ TABLE[(reg >> _SHIFT) ^ byte]
    if CRC_REFOUT:
        reg = _reflect(reg, CRC_WIDTH)
    return reg ^ CRC_XOROUT


_IS_CCITT_FALSE = (CRC_WIDTH, CRC_POLY, CRC_REFIN, CRC_REFOUT, CRC_XOROUT) == (
    16, 0x1021, False, False, 0)


def crc16(data: bytes) -> int:
    """Return the CRC-16 of `data` (CRC-16/CCITT-FALSE: check value 0x29B1 on b"123456789")."""
    if _IS_CCITT_FALSE:
        return binascii.crc_hqx(data, CRC_INIT)
    return crc16_table(data)  # pragma: no cover - only if the spec changes the CRC
