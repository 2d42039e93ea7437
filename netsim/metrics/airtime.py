"""What one engine run put on the air, and the energy it cost: the run's airtime meter.

Per physics step, `AirtimeMeter.charge` charges each robot's CPU, radio and wheel energy into
its `EnergyMeter`: the transmit airtime of every frame the engine's frame log has resolved
since the last step, the receive airtime of the frames the medium delivered, the CPU cycles
the robots counted and their wheel speeds. `bytes_on_air` sums the bytes of the frames that
went on air, for the timeseries. It observes the run; nothing flows back (docs/metrics.md).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from netsim.engine.trace import PENDING, FrameLog
from netsim.metrics.meters import EnergyMeter


class AirtimeMeter:
    """Airtime and energy accounting of one engine run (moved from the run loop, decision 0832).

    Both walks over the frame log (the step's airtime, the sample's bytes) cover the prefix of
    frames whose fate is settled (on air, or dropped without going on air), each with its own
    cursor, so that each frame is charged once and a call costs O(new frames).

    Attributes:
        energy: the per-robot charge by component and the battery curve.
        rx_frame_us: the airtime a reception is charged at (a full-budget frame).
    """

    def __init__(self, n_robots: int, rx_frame_us: float) -> None:
        self.energy = EnergyMeter(n_robots)
        self.rx_frame_us = rx_frame_us
        self._n = n_robots
        self._cycles = np.zeros(n_robots)
        self._rx_us = np.zeros(n_robots)
        self._frames_charged = 0  # frames whose airtime the energy meter has charged
        self._frames_summed = 0  # frames whose bytes on air are in _bytes_summed
        self._bytes_summed = 0

    def charge(self, dt_s: float, cycles: Sequence[int], log: FrameLog,
               delivered_to: Sequence[int], velocities: np.ndarray,
               wheel_base_m: float) -> None:
        """Charge one physics step of dt_s.

        Args:
            dt_s: the step.
            cycles: each robot's CPU cycles so far (a running count).
            log: the engine's frame log.
            delivered_to: each robot's frames received so far (the medium's count).
            velocities: the true (v_m_s, omega_rad_s) per robot, (N, 2).
            wheel_base_m: the robots' wheel base.
        """
        cycles_now = np.array(cycles)
        tx = np.zeros(self._n)
        # Walk the frame log in id order up to the first frame still waiting for the
        # channel; each frame's airtime is charged once, when it is resolved.
        k = self._frames_charged
        while k < len(log.sender) and (log.start_us[k] >= 0 or log.status[k] != PENDING):
            if log.start_us[k] >= 0:
                tx[log.sender[k]] += log.airtime_us[k]
            k += 1
        self._frames_charged = k
        # Receptions are charged at the airtime of a full-budget frame (an upper bound: no
        # packet is larger than the budget) because the medium counts frames, not bytes.
        rx = np.array(delivered_to, dtype=float) * self.rx_frame_us
        wheel = np.abs(velocities[:, 0]) + np.abs(velocities[:, 1]) * (wheel_base_m / 2)
        self.energy.tick(dt_s, cycles_now - self._cycles, tx, rx - self._rx_us, wheel)
        self._cycles = cycles_now
        self._rx_us = rx

    def bytes_on_air(self, log: FrameLog) -> int:
        """Return the bytes of every frame that has gone on air so far.

        A running sum over the prefix of frames whose fate is settled (as in `charge`), plus a
        scan of the few still pending, so a sample costs O(new frames), not O(all frames).
        """
        k, on_air = self._frames_summed, self._bytes_summed
        starts, sizes, status = log.start_us, log.n_bytes, log.status
        while k < len(starts) and (starts[k] >= 0 or status[k] != PENDING):
            if starts[k] >= 0:
                on_air += sizes[k]
            k += 1
        self._frames_summed, self._bytes_summed = k, on_air
        pending = zip(sizes[k:], starts[k:], strict=True)
        return int(on_air + sum(b for b, s in pending if s >= 0))  # int sum
