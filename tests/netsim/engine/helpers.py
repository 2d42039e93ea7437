import numpy as np

from netsim.engine import ArrayGeometry, EngineConfig, MacConfig, Simulation, UnitDisk


def small_sim(pos, mac="aloha", range_m=1.5, agents=None, **kw):
    mac_kw = kw.pop("mac_kw", {})
    cfg = EngineConfig(mac=MacConfig(kind=mac, **mac_kw), loss=kw.pop("loss", UnitDisk(range_m)),
                       **kw)
    pos = np.asarray(pos, dtype=float)
    return Simulation(cfg, ArrayGeometry(pos), agents or [None] * len(pos))


def outcomes(sim):
    """{(frame_id, receiver): outcome name}."""
    r = sim.receptions_df()
    return {
        (int(f), int(x)): str(o)
        for f, x, o in zip(r["frame_id"], r["receiver"], r["outcome"], strict=True)
    }


class EpochLinks:
    """A scripted link provider: a fixed link set per (sender, epoch of `epoch_us`), epochs 0-3."""

    def __init__(self, sets, epoch_us):
        self.sets, self.epoch_us = sets, epoch_us

    def links(self, sender, now_us):
        return self.sets[(sender, min(now_us // self.epoch_us, 3))]


class BroadcastStub:
    """An engine agent that sends one 90-byte frame every tick and ignores what it hears."""

    def on_tick(self, now_us):
        return [bytes(90)]

    def on_frame(self, frame, now_us, rssi_dbm):
        pass
