"""The SimPy engine: robot tasks, the radio medium, MACs, loss, connectivity and traces.

Public entry points: `Simulation`, `SimConfig`, `MacConfig`, `RobotTiming`, `ComputeCost`,
`UnitDisk`, `LogDistance`, `GilbertElliott`, `WallRaster`, `ArrayGeometry`, the schedules
in `netsim.engine.connectivity` and `run_channel` in `netsim.engine.channel`.
"""

from netsim.engine.clock import Agent, ComputeCost, RobotTiming
from netsim.engine.loss import ArrayGeometry, GilbertElliott, LogDistance, UnitDisk, WallRaster
from netsim.engine.mac import MacConfig
from netsim.engine.radio import PROFILES, RadioProfile
from netsim.engine.sim import SimConfig, Simulation

__all__ = [
    "PROFILES",
    "Agent",
    "ArrayGeometry",
    "ComputeCost",
    "GilbertElliott",
    "LogDistance",
    "MacConfig",
    "RadioProfile",
    "RobotTiming",
    "SimConfig",
    "Simulation",
    "UnitDisk",
    "WallRaster",
]
