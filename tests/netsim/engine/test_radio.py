import pytest

from netsim.engine.radio import (
    BLE_EXT_ADV,
    ESPNOW_V1,
    ESPNOW_V2,
    IEEE_802154,
    PROFILES,
    RADIOS,
    profile,
)
from netsim.errors import UsageError


# Hand-computed from the layouts in netsim/engine/radio.py (not from the code's formula).
@pytest.mark.parametrize(
    ("radio", "payload", "airtime_us"),
    [
        (ESPNOW_V1, 1, 192 + 44 * 8),  # 544
        (ESPNOW_V1, 110, 192 + 153 * 8),  # 1416
        (ESPNOW_V1, 250, 192 + 293 * 8),  # 2536
        (ESPNOW_V2, 1470, 192 + 1513 * 8),  # 12296
        (IEEE_802154, 1, (6 + 11 + 1) * 32),  # 576
        (IEEE_802154, 110, (6 + 11 + 110) * 32),  # 4064
        (IEEE_802154, 116, 127 * 32 + 6 * 32),  # full 127 B PSDU: 4256
        (BLE_EXT_ADV, 1, (1 + 4 + 2 + 9 + 4 + 1 + 3) * 8),  # 192
        (BLE_EXT_ADV, 242, (1 + 4 + 2 + 255 + 3) * 8),  # full 255 B PDU: 2120
    ],
)
def test_airtime_matches_the_frame_layout_to_the_microsecond(radio, payload, airtime_us):
    assert radio.airtime_us(payload) == airtime_us


def test_802154_psdu_and_ble_pdu_limits():
    # 127 B PSDU incl. FCS = 11 B overhead + 116 B payload; 255 B BLE PDU payload.
    assert IEEE_802154.mac_overhead_bytes + IEEE_802154.max_payload_bytes == 127
    assert BLE_EXT_ADV.max_payload_bytes + 9 + 4 == 255


def test_non_integer_rate_rounds_up():
    from netsim.engine.radio import RadioProfile

    r = RadioProfile("odd", 100, 3_000_000, 10, 0)
    assert r.airtime_us(3) == 10 + 8  # 24 bits at 3 Mbit/s = 8 us exactly
    assert r.airtime_us(1) == 10 + 3  # 8 bits = 2.67 us -> 3


@pytest.mark.parametrize("payload", [0, -1, 251])
def test_payload_outside_mtu_is_a_usage_error(payload):
    with pytest.raises(UsageError, match=r"frame_bytes must be in 1\.\.250"):
        ESPNOW_V1.airtime_us(payload)


def test_unknown_radio_names_the_choices_and_the_input():
    with pytest.raises(UsageError, match=r"--radio: got 'wifi6'; allowed one of espnow-v1, "
                       r"espnow-v2, ieee802154 \(= 802\.15\.4\), ble-ext-adv \(= ble-ext\)"):
        profile("wifi6", "--radio")
    assert set(PROFILES) == {"espnow-v1", "espnow-v2", "ieee802154", "ble-ext-adv"}


@pytest.mark.parametrize(
    ("spelling", "radio"),
    [("802.15.4", IEEE_802154), ("ieee802154", IEEE_802154), ("ble-ext", BLE_EXT_ADV),
     ("ble-ext-adv", BLE_EXT_ADV), ("espnow-v1", ESPNOW_V1), ("espnow-v2", ESPNOW_V2)],
)
def test_aliases_give_the_canonical_profile(spelling, radio):
    assert profile(spelling) is radio


def test_one_name_per_radio():
    spellings = [s for r in RADIOS for s in (r.name, *r.aliases)]
    assert len(spellings) == len(set(spellings))  # no alias shadows another radio


def test_the_largest_mtu_is_the_protocol_spec_frame_limit():
    from netsim_protocol._generated import LIMITS_MAX_FRAME_BYTES

    from netsim.scenario import SCHEMA

    assert max(r.max_payload_bytes for r in RADIOS) == LIMITS_MAX_FRAME_BYTES == 1470
    assert SCHEMA["stack"]["budget_bytes"].hi == LIMITS_MAX_FRAME_BYTES
