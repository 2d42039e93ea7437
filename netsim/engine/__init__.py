"""The SimPy engine: robot tasks, the radio medium, MACs, loss, connectivity and traces.

Public entry points: `Simulation`, `EngineConfig`, `MacConfig`, `RobotTiming`, `ComputeCost`,
`UnitDisk`, `LogDistance`, `GilbertElliott`, `WallRaster`, `ArrayGeometry`, the schedules
in `netsim.engine.connectivity` and `run_channel` in `netsim.engine.channel`.
"""

from netsim.engine.clock import Agent, ComputeCost, RobotTiming
from netsim.engine.geometry import ArrayGeometry, WallRaster
from netsim.engine.loss import GilbertElliott, LogDistance, UnitDisk
from netsim.engine.mac import MacConfig
from netsim.engine.radio import PROFILES, RadioProfile
from netsim.engine.simulation import EngineConfig, Simulation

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
    "EngineConfig",
    "Simulation",
    "UnitDisk",
    "WallRaster",
]
