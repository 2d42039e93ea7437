import pytest

from netsim.engine.radio import BLE_EXT_ADV, ESPNOW_V1, ESPNOW_V2, IEEE_802154, PROFILES, profile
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


def test_unknown_radio_names_the_choices():
    with pytest.raises(UsageError, match="espnow-v1"):
        profile("wifi6")
    assert set(PROFILES) == {"espnow-v1", "espnow-v2", "ieee802154", "ble-ext-adv"}
