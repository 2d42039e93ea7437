"""AirtimeMeter: each frame's airtime charged once when its fate is settled; bytes on air."""

import numpy as np

from netsim.engine.trace import ACCESS_FAIL, FrameLog
from netsim.metrics.airtime import AirtimeMeter
from netsim.metrics.meters import EnergyMeter

DT_S = 0.05
STILL = np.zeros((2, 2))


def _log() -> tuple[FrameLog, int]:
    log = FrameLog()
    log.started(log.new(sender=0, n_bytes=40, now_us=0, airtime_us=600), now_us=10)
    f1 = log.new(sender=1, n_bytes=50, now_us=0, airtime_us=700)  # waits for the channel
    log.started(log.new(sender=1, n_bytes=60, now_us=0, airtime_us=800), now_us=20)
    log.started(log.new(sender=0, n_bytes=70, now_us=0, airtime_us=900), now_us=30)
    return log, f1


def test_airtime_is_charged_once_and_not_past_a_pending_frame():
    log, f1 = _log()
    meter = AirtimeMeter(2, rx_frame_us=1000.0)
    ref = EnergyMeter(2)
    meter.charge(DT_S, [0, 0], log, [0, 0], STILL, 0.1)
    # Only frame 0 is charged: frame 1 is pending, so frames 2 and 3 wait behind it.
    ref.tick(DT_S, np.zeros(2), np.array([600.0, 0.0]), np.zeros(2), np.zeros(2))
    log.dropped(f1, ACCESS_FAIL)  # settled without going on air: no airtime
    meter.charge(DT_S, [0, 0], log, [0, 0], STILL, 0.1)
    ref.tick(DT_S, np.zeros(2), np.array([900.0, 800.0]), np.zeros(2), np.zeros(2))
    meter.charge(DT_S, [0, 0], log, [0, 0], STILL, 0.1)  # nothing new
    ref.tick(DT_S, np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2))
    for k in ref.charge_mas:
        assert meter.energy.charge_mas[k].tolist() == ref.charge_mas[k].tolist(), k


def test_cpu_receptions_and_wheels_are_charged_by_their_increments():
    log = FrameLog()
    meter = AirtimeMeter(2, rx_frame_us=1000.0)
    ref = EnergyMeter(2)
    vel = np.array([[0.05, 0.0], [-0.02, 1.0]])
    meter.charge(DT_S, [1_000_000, 0], log, [3, 1], vel, 0.1)
    meter.charge(DT_S, [3_000_000, 500], log, [5, 1], vel, 0.1)
    wheel = np.abs(vel[:, 0]) + np.abs(vel[:, 1]) * 0.05
    ref.tick(DT_S, np.array([1e6, 0.0]), np.zeros(2), np.array([3000.0, 1000.0]), wheel)
    ref.tick(DT_S, np.array([2e6, 500.0]), np.zeros(2), np.array([2000.0, 0.0]), wheel)
    for k in ref.charge_mas:
        assert meter.energy.charge_mas[k].tolist() == ref.charge_mas[k].tolist(), k
    # (rx and listen draw the same current by default: the CPU and the motors tell them apart)
    assert meter.energy.charge_mas["cpu"][0] > meter.energy.charge_mas["cpu"][1]
    assert meter.energy.charge_mas["motor"][1] > meter.energy.charge_mas["motor"][0]


def test_bytes_on_air_counts_started_frames_behind_a_pending_one():
    log, f1 = _log()
    meter = AirtimeMeter(2, rx_frame_us=1000.0)
    assert meter.bytes_on_air(log) == 40 + 60 + 70
    log.started(f1, now_us=40)
    assert meter.bytes_on_air(log) == 40 + 50 + 60 + 70
    log.started(log.new(sender=0, n_bytes=5, now_us=50, airtime_us=100), now_us=50)
    assert meter.bytes_on_air(log) == 225
