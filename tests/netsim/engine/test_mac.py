"""MAC timings to the microsecond on a quiet channel, deferral, drops, access failures."""

import numpy as np
import pytest

from netsim.engine import MacConfig
from netsim.engine.channel import ChannelConfig
from netsim.errors import UsageError

from .helpers import small_sim

PAIR = [[0.0, 0.0], [1.0, 0.0]]
AIR = 192 + 93 * 8  # 50 B ESP-NOW frame


def _starts(sim):
    f = sim.frames_df()
    return f.start_us.tolist(), f.status.astype(str).tolist()


def test_dcf_alone_waits_difs_plus_backoff_slots_plus_sense_delay():
    sim = small_sim(PAIR, mac="espnow")
    sim.add_traffic(0, np.arange(300) * 10_000, bytes(50))
    sim.run(3_100_000)
    starts, _ = _starts(sim)
    waits = np.asarray(starts) - np.arange(300) * 10_000 - 50 - 20
    assert set((waits % 20).tolist()) == {0}
    assert waits.min() >= 0 and waits.max() <= 31 * 20
    assert len(set((waits // 20).tolist())) > 25  # the backoff counter really is random


def test_csma_ca_154_alone_backoff_cca_turnaround():
    sim = small_sim(PAIR, mac="csma-ca-154", radio="ieee802154")
    sim.add_traffic(0, np.arange(300) * 10_000, bytes(50))
    sim.run(3_100_000)
    starts, _ = _starts(sim)
    waits = np.asarray(starts) - np.arange(300) * 10_000 - 128 - 192
    assert set((waits % 320).tolist()) == {0}
    assert sorted(set((waits // 320).tolist())) == list(range(8))  # random(0 .. 2^3 - 1)


def test_slotted_aloha_starts_on_slot_boundaries():
    sim = small_sim(PAIR, mac="slotted-aloha", mac_kw={"slot_us": 1000})
    sim.add_traffic(0, np.array([0, 1, 999, 5000, 5001]), bytes(50))
    sim.run(100_000)
    starts, _ = _starts(sim)
    assert starts == [0, 1000, 2000, 5000, 6000]


def test_csma_defers_to_a_sensed_frame():
    sim = small_sim(PAIR, mac="csma", mac_kw={"sense_delay_us": 0})
    sim.add_traffic(0, np.array([0]), bytes(50))
    sim.add_traffic(1, np.array([100]), bytes(50))
    sim.run(100_000)
    starts, _ = _starts(sim)
    assert starts[0] == 0 and starts[1] >= AIR


def test_csma_sense_delay_is_the_vulnerable_window():
    sim = small_sim(PAIR + [[0.5, 0.5]], mac="csma", mac_kw={"sense_delay_us": 50})
    sim.add_traffic(0, np.array([0]), bytes(50))
    sim.add_traffic(1, np.array([30]), bytes(50))  # senses idle: 0 is not detectable yet
    sim.run(100_000)
    starts, _ = _starts(sim)
    assert starts == [50, 80]
    r = sim.receptions_df()
    assert set(r[r.receiver == 2].outcome.astype(str)) == {"collided"}


def test_dcf_freezes_its_countdown_while_the_medium_is_busy():
    # Station 1 is counting down when 0's frame starts; it must not transmit before 0 ends
    # + DIFS, and its remaining slots are kept (so it waits at most CW slots after that).
    for seed in range(20):
        sim = small_sim(PAIR, mac="espnow", seed=seed, mac_kw={"sense_delay_us": 0})
        sim.add_traffic(0, np.array([0]), bytes(50))
        sim.add_traffic(1, np.array([10]), bytes(50))
        sim.run(100_000)
        (s0, s1), _ = _starts(sim)
        if s1 < s0:
            continue  # 1 drew the shorter backoff: it went first and 0 deferred
        assert s1 >= s0 + AIR + 50
        assert s1 <= s0 + AIR + 50 + 31 * 20


def test_queue_overflow_is_counted_as_a_drop():
    sim = small_sim(PAIR, mac="aloha", mac_kw={"queue_frames": 8})
    sim.add_traffic(0, np.zeros(20, dtype=np.int64), bytes(50))
    sim.run(1_000_000)
    _, status = _starts(sim)
    assert status.count("sent") == 9 and status.count("queue_drop") == 11
    assert sim.summary()["queue_drops"] == 11


def test_csma_ca_channel_access_failure_after_five_busy_ccas():
    # Station 0 transmits long frames back to back; station 1's CCAs keep finding it busy.
    sim = small_sim(PAIR, mac="csma-ca-154", radio="ieee802154")
    sim.macs[0] = sim.macs[0]
    from netsim.engine.mac import AlohaMac

    jam = AlohaMac(
        0, MacConfig("aloha", queue_frames=1000), sim.medium, sim.frame_log, sim.macs[0].rng
    )
    sim.macs[0] = jam
    sim.medium.macs[0] = jam
    sim.add_traffic(0, np.zeros(400, dtype=np.int64), bytes(116))
    sim.add_traffic(1, np.array([1000]), bytes(20))
    sim.run(2_000_000)
    f = sim.frames_df()
    assert f[f.sender == 1].status.astype(str).tolist() == ["access_fail"]


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"kind": "tdma"}, "mac"),
        ({"queue_frames": 0}, "queue_frames"),
        ({"sense_delay_us": -1}, "sense_delay_us"),
        ({"cw": 5000}, "cw"),
        ({"min_be": 6, "max_be": 5}, "min_be"),
    ],
)
def test_bad_mac_config_names_the_field(kw, field):
    with pytest.raises(UsageError, match=field):
        MacConfig(**kw)


def test_frame_larger_than_the_mtu_is_a_usage_error():
    sim = small_sim(PAIR)
    with pytest.raises(UsageError, match="1..250"):
        sim.send(0, bytes(251), 0)


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"load": -0.5}, "--load"),
        ({"load": 0.0}, "--load"),
        ({"nodes": 0}, "--nodes"),
        ({"frame_bytes": 300}, "--frame-bytes"),
        ({"mac": "tdma"}, "--mac"),
        ({"duration_s": -1.0}, "--duration"),
        ({"sense_delay_us": -3}, "--sense-delay-us"),
        ({"radio": "lora"}, "radio"),
    ],
)
def test_bad_channel_config_names_the_parameter(kw, field):
    with pytest.raises(UsageError, match=field):
        ChannelConfig(**kw)


def test_bad_sim_config_names_the_field():
    from netsim.engine import EngineConfig, UnitDisk

    with pytest.raises(UsageError, match="EngineConfig.loss"):
        EngineConfig(loss="unit-disk")
    with pytest.raises(UsageError, match="seed"):
        EngineConfig(seed=-1)
    with pytest.raises(UsageError, match="radio: got .wifi.; allowed one of espnow-v1"):
        EngineConfig(radio="wifi")
    with pytest.raises(UsageError, match="capture_db"):
        EngineConfig(capture_db=-3.0)
    with pytest.raises(UsageError, match="range_m"):
        UnitDisk(range_m=-1.0)


def test_carrier_sense_range_decides_who_defers():
    from netsim.engine import UnitDisk

    pos = [[0.0, 0.0], [3.0, 0.0], [1.5, 0.0]]  # 0 and 1 decode each other; sink 2 between
    for cs_range, want in ((2.0, "collided"), (4.0, "delivered")):
        sim = small_sim(
            pos, mac="csma", loss=UnitDisk(4.0, cs_range_m=cs_range), mac_kw={"sense_delay_us": 0}
        )
        sim.add_traffic(0, np.array([0]), bytes(50))
        sim.add_traffic(1, np.array([300]), bytes(50))
        sim.run(100_000)
        r = sim.receptions_df()
        at_sink = r[r.receiver == 2].outcome.astype(str).tolist()
        assert at_sink == [want, want]


# --- the registry: names, the radios each MAC runs on, idle access = the state machine's ---

from netsim.engine.mac import MACS, idle_access, macs_for, resolve  # noqa: E402
from netsim.engine.radio import PROFILES, RADIOS  # noqa: E402

# Each test runs on the compiled medium and on the reference (conftest.py, decision 0990).
pytestmark = pytest.mark.usefixtures("both_media")


def _idle_waits(radio, mac, n=600, gap_us=20_000, payload=50):
    """Enqueue-to-air waits of a lone sender, frames far enough apart never to queue."""
    sim = small_sim(PAIR, mac=mac, radio=radio)
    # Arrivals off any slot grid: a fixed pseudo-random offset inside each gap.
    offsets = np.random.default_rng(7).integers(0, 5_000, n)
    arrivals = np.arange(n) * gap_us + offsets
    sim.add_traffic(0, arrivals, bytes(payload))
    sim.run(int(arrivals[-1]) + gap_us)
    f = sim.frames_df()
    assert (f.status.astype(str) == "sent").all()
    return (f.start_us - f.enqueue_us).to_numpy()


@pytest.mark.parametrize(
    ("radio", "mac"), [(r.name, m) for r in RADIOS for m in macs_for(r.name)]
)
def test_idle_access_is_what_the_engine_does(radio, mac):
    acc = idle_access(MacConfig(kind=mac), PROFILES[radio])
    waits = _idle_waits(radio, mac)
    assert waits.min() >= 0 and waits.max() <= acc.max_us
    if waits.std() == 0:  # deterministic MACs: exactly the formula
        assert waits[0] == acc.mean_us == acc.max_us
    else:  # uniform random draws: the sample mean agrees, and (the draws being uniform)
        # the mean is exactly midway between the shortest and the longest wait
        assert abs(waits.mean() - acc.mean_us) < 4 * waits.std() / np.sqrt(len(waits))
        if mac != "slotted-aloha":  # its extremes need arrivals on or 1 us after a boundary
            assert waits.max() == acc.max_us
            assert waits.min() + waits.max() == 2 * acc.mean_us


def test_every_radio_default_mac_runs_on_it_and_bound_macs_name_real_radios():
    for r in RADIOS:
        assert MACS[r.default_mac].runs_on(r.name)
    for m in MACS.values():
        assert m.radios is None or set(m.radios) <= set(PROFILES)
    assert PROFILES["espnow-v1"].default_mac == "espnow"
    assert PROFILES["ieee802154"].default_mac == "csma-ca-154"
    assert PROFILES["ble-ext-adv"].default_mac == "aloha"  # advertising never senses


@pytest.mark.parametrize(
    ("mac", "radio", "want"),
    [
        ("csma-ca-154", None, ("csma-ca-154", "ieee802154")),  # the MAC implies its PHY
        ("espnow", None, ("espnow", "espnow-v1")),
        ("aloha", None, ("aloha", "espnow-v1")),
        (None, "802.15.4", ("csma-ca-154", "ieee802154")),  # the radio implies its MAC
        (None, "ble-ext", ("aloha", "ble-ext-adv")),
        ("csma", "ble-ext", ("csma", "ble-ext-adv")),
        ("espnow", "espnow-v2", ("espnow", "espnow-v2")),
    ],
)
def test_resolve_gives_canonical_names(mac, radio, want):
    assert resolve(mac, radio) == want


@pytest.mark.parametrize(
    ("mac", "radio", "pattern"),
    [
        ("csma-ca-154", "espnow-v1",
         r"--mac 'csma-ca-154' does not run on --radio 'espnow-v1' \(it runs on ieee802154\); "
         r"allowed on espnow-v1: aloha, slotted-aloha, csma, espnow$"),
        ("espnow", "802.15.4",
         r"--mac 'espnow' does not run on --radio 'ieee802154' \(it runs on "
         r"espnow-v1/espnow-v2\); allowed on ieee802154: aloha, slotted-aloha, csma, csma-ca-154"),
        ("tdma", None, r"--mac: got 'tdma'; allowed one of aloha"),
        ("aloha", "lora", r"--radio: got 'lora'; allowed one of espnow-v1"),
    ],
)
def test_resolve_refuses_unknown_and_mismatched_names(mac, radio, pattern):
    with pytest.raises(UsageError, match=pattern):
        resolve(mac, radio)


def test_channel_config_implies_the_phy_and_refuses_a_foreign_mac():
    cfg = ChannelConfig(mac="csma-ca-154", frame_bytes=110)
    assert cfg.radio == "ieee802154" and cfg.frame_time_us == 4064  # not 1416: the 154 PHY
    assert ChannelConfig(mac="aloha", radio="ble-ext").radio == "ble-ext-adv"
    with pytest.raises(UsageError, match="does not run on --radio 'ble-ext-adv'"):
        ChannelConfig(mac="espnow", radio="ble-ext")
