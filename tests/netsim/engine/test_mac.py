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
    from netsim.engine import SimConfig, UnitDisk

    with pytest.raises(UsageError, match="SimConfig.loss"):
        SimConfig(loss="unit-disk")
    with pytest.raises(UsageError, match="seed"):
        SimConfig(seed=-1)
    with pytest.raises(UsageError, match="radio must be one of"):
        SimConfig(radio="wifi")
    with pytest.raises(UsageError, match="capture_db"):
        SimConfig(capture_db=-3.0)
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
