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
