"""Radio profiles and airtime from the frame layout.

airtime_us(payload) = phy_header_us + ceil((mac_overhead_bytes + payload_bytes) * 8 * 1e6 /
bit_rate_bps), i.e. a fixed preamble + PHY header time plus every MAC byte at the PHY rate.
Layouts (see docs/decisions/0202-airtime-formula.md and ../shared/REFERENCES.md):

- ESP-NOW v1/v2: 802.11b DSSS at 1 Mbit/s with the long preamble (144 us preamble + 48 us PLCP
  header = 192 us); vendor-specific action frame with 43 B of MAC overhead (24 B header,
  1 B category, 3 B OUI, 4 B random, 7 B vendor element, 4 B FCS). Payload <= 250 B (v1) or
  1470 B (v2). Broadcast: no ACK.
- IEEE 802.15.4 (2.4 GHz O-QPSK, 250 kbit/s = 32 us per byte): 6 B SHR + PHR (192 us); a
  broadcast data frame with PAN-id compression and short addresses carries 9 B MAC header
  (2 FCF + 1 seq + 2 dst PAN + 2 dst 0xFFFF + 2 src) + 2 B FCS = 11 B, so the 127 B PSDU
  leaves 116 B of payload.
- BLE extended advertising (LE 1M, 8 us per byte): 1 B preamble + 4 B access address (40 us),
  then 2 B PDU header, a 9 B extended header (1 B length/AdvMode + 6 B AdvA + 2 B ADI), a
  4 B AD structure header (length, type 0xFF, 2 B company id) and 3 B CRC = 18 B overhead; the
  255 B PDU payload limit leaves 255 - 9 - 4 = 242 B of application payload. One AUX_ADV_IND
  on one secondary channel; the primary-channel ADV_EXT_IND pointers are not modelled.

`RADIOS` is the one registry of radios (docs/decisions/0805-one-name-per-radio.md): every
command, the scenario schema and the reports look names up here with `profile`, which also
accepts the older spellings in `aliases` and returns the profile under its canonical name.
Adding a radio is one entry in `RADIOS` (its default MAC must be a MAC of
`netsim.engine.mac.MACS` that runs on it; a test checks it).
"""

from __future__ import annotations

from dataclasses import dataclass

from netsim.errors import UsageError


@dataclass(frozen=True, slots=True)
class RadioProfile:
    """One radio's frame layout and rate.

    Attributes:
        name: the profile's canonical name (the one outputs print).
        max_payload_bytes: the largest application payload (the radio MTU).
        bit_rate_bps: PHY rate of the MAC bytes.
        phy_header_us: time of preamble + PHY header.
        mac_overhead_bytes: MAC header, trailer and FCS bytes sent at the PHY rate.
        default_mac: the MAC this radio uses when none is named (a `netsim.engine.mac.MACS`
            name).
        aliases: other spellings accepted for `name` on input.
    """

    name: str
    max_payload_bytes: int
    bit_rate_bps: int
    phy_header_us: int
    mac_overhead_bytes: int
    default_mac: str = "aloha"
    aliases: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.max_payload_bytes < 1:
            raise UsageError(f"radio {self.name}: max_payload_bytes must be >= 1")
        if self.bit_rate_bps < 1:
            raise UsageError(f"radio {self.name}: bit_rate_bps must be >= 1")
        if self.phy_header_us < 0 or self.mac_overhead_bytes < 0:
            raise UsageError(f"radio {self.name}: header sizes must be >= 0")

    def airtime_us(self, payload_bytes: int) -> int:
        """Airtime of one frame carrying `payload_bytes`, rounded up to the microsecond.

        Raises:
            UsageError: the payload is empty or larger than the radio MTU.
        """
        if not 0 < payload_bytes <= self.max_payload_bytes:
            raise UsageError(
                f"frame of {payload_bytes} B: frame_bytes must be in 1..{self.max_payload_bytes}"
                f" for radio {self.name}"
            )
        bits = (self.mac_overhead_bytes + payload_bytes) * 8
        # Integer ceil of bits * 1e6 / rate: exact at every rate, no float rounding.
        return self.phy_header_us + -(-bits * 1_000_000 // self.bit_rate_bps)


ESPNOW_V1 = RadioProfile("espnow-v1", 250, 1_000_000, 192, 43, "espnow")
ESPNOW_V2 = RadioProfile("espnow-v2", 1470, 1_000_000, 192, 43, "espnow")
IEEE_802154 = RadioProfile("ieee802154", 116, 250_000, 192, 11, "csma-ca-154", ("802.15.4",))
# Advertising never senses the carrier: its own access is ALOHA.
BLE_EXT_ADV = RadioProfile("ble-ext-adv", 242, 1_000_000, 40, 18, "aloha", ("ble-ext",))

RADIOS: tuple[RadioProfile, ...] = (ESPNOW_V1, ESPNOW_V2, IEEE_802154, BLE_EXT_ADV)
DEFAULT_RADIO = "espnow-v1"

# Canonical name -> profile (the names outputs print), and every accepted spelling -> profile.
PROFILES: dict[str, RadioProfile] = {p.name: p for p in RADIOS}
_BY_SPELLING: dict[str, RadioProfile] = {
    **{a: p for p in RADIOS for a in p.aliases},
    **PROFILES,
}


def radio_names() -> str:
    """List the radio names for help texts and errors: canonical, each alias after `=`."""
    return ", ".join(p.name + "".join(f" (= {a})" for a in p.aliases) for p in RADIOS)


def profile(name: str, where: str = "radio") -> RadioProfile:
    """Look a radio profile up by its canonical name or an alias.

    Args:
        name: the spelling given.
        where: how to name the input in an error (`--radio`, `file.toml: radio.profile`).

    Raises:
        UsageError: unknown name (the message lists the known ones).
    """
    try:
        return _BY_SPELLING[name]
    except (KeyError, TypeError):
        raise UsageError(f"{where}: got {name!r}; allowed one of {radio_names()}") from None
