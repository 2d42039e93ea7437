"""Packet-budget validator: does a scenario's traffic fit its radio, worked out from frame layouts.

The model is analytic and every figure is derived from the frame layout of the radio, so that
a test can hold it to a hand calculation. Assumptions (also returned in the report):

- every robot sends exactly one broadcast frame per tick (the PDE always builds one packet);
- without a measured packet trace, every packet is `budget_bytes` long (the PDE fills the
  budget while there are dirty blocks: the worst case and the paper's ~110-byte operating
  point); with a trace, the measured mean, rounded up to whole bytes, is used;
- all robots within radio range of each other share one collision domain (carrier sense
  reaches as far as reception); with `range_m` below the arena's diagonal the domain is the
  expected number of robots in one range disk at uniform density; `domain_robots` or
  `all_in_range` set it instead, and the report names where its figure came from;
- the traffic fits when the busiest constraint stays at or below `max_utilisation`, by
  default `DEFAULT_MAX_UTILISATION` (0.7), below saturation: near capacity a CSMA broadcast
  channel loses many frames to collisions (docs/decisions/0853-budget-geometry-and-threshold.md);
- broadcasts are never acknowledged, so no SIFS/ACK; a frame's airtime and its channel access
  cost (the mean access time of the scenario's MAC on an idle medium) are the engine's own
  (`netsim.engine.radio`, `netsim.engine.mac`); a MAC that does not sense the carrier
  carries at most its ALOHA share of the airtime;
- a tick's packet is deferred when it finds the medium busy; Poisson arrivals see time
  averages, so the share deferred is min(1, utilisation).

The verdict is for the exploring steady state. `dissemination_load` adds, for each
dissemination policy, the load while exploring and at consistency (every map equal, the
digest policy's Trickle timer at Imax), beacons included; its model and assumptions are
docs/decisions/0870-channel-load-per-dissemination-policy.md.
"""

from __future__ import annotations

import dataclasses
import math
import subprocess
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from netsim_protocol import detmath
from netsim_protocol._generated import (
    DIGEST_COUNT_BYTES,
    DIGEST_ENTRY_BYTES,
    PACKET_OVERHEAD_BYTES,
)
from netsim_protocol.dissemination import DISSEMINATIONS

from netsim import provenance
from netsim.engine.mac import MACS, MacConfig, idle_access
from netsim.engine.radio import RadioProfile, profile
from netsim.errors import UsageError
from netsim.scenario import BUDGET_MIN_BYTES, SimConfig

# Airtime and access come from the engine (netsim.engine.radio, netsim.engine.mac): one
# formula for the simulator and this report (docs/decisions/0805-one-name-per-radio.md).
# ESP-NOW may run its 802.11b PHY faster than 1 Mbps; the 192 us long preamble + PLCP header
# is the same at every 802.11b rate.
WIFI_B_RATES_MBPS = (1.0, 2.0, 5.5, 11.0)
# BLE 5 extended advertising, LE 1M, besides the AUX_ADV_IND the engine models: an
# ADV_EXT_IND on each of the 3 primary channels (PDU header 2 + extended header 7: length/mode
# 1, flags 1, ADI 2, AuxPtr 3 + CRC 3 = 12 B after the preamble and access address), at least
# T_MAFS = 300 us before the AUX_ADV_IND, which goes on one of 37 secondary channels.
BLE_PRIMARY_PDU_BYTES = 12
BLE_MAFS_US = 300.0
BLE_SECONDARY_CHANNELS = 37

# ESP32-S3: 512 KiB internal SRAM; the default single-app partition table gives the app 1 MiB
# of flash (ESP-IDF "Single factory app, no OTA").
ESP32S3_SRAM_BYTES = 512 * 1024
ESP32S3_APP_FLASH_BYTES = 1024 * 1024

# The load/capacity that still counts as fitting: the engine's own ESP-NOW DCF with 40 Poisson
# senders in one domain loses 7.6 % of frames to collisions at a utilisation of 0.63 and
# 10.4 % at 0.76 (`netsim channel`, decision 0853); 0.7 keeps about one frame in eleven lost.
DEFAULT_MAX_UTILISATION = 0.7


@dataclass(frozen=True, slots=True)
class Domain:
    """How many robots share one collision domain, and where that figure came from."""

    robots: int
    source: str


@dataclass(frozen=True, slots=True)
class Airtime:
    """Per-frame cost on the medium for one payload size."""

    frame_us: float  # the frame itself, preamble to FCS
    access_us: float  # mean channel access on an idle medium (gaps + backoff)

    @property
    def per_frame_us(self) -> float:
        """Medium time one frame costs, access included."""
        return self.frame_us + self.access_us


def radio_at(radio: str, phy_mbps: float = 1.0) -> RadioProfile:
    """Return the engine's profile of `radio`, with ESP-NOW's 802.11b PHY at `phy_mbps`."""
    rp = profile(radio)
    if rp.name.startswith("espnow") and phy_mbps != 1.0:
        rp = dataclasses.replace(rp, bit_rate_bps=round(phy_mbps * 1_000_000))
    return rp


def airtime(radio: str, mac: str, payload_bytes: int, phy_mbps: float = 1.0) -> Airtime:
    """Airtime and mean idle access of one broadcast frame of `payload_bytes` (engine's).

    For BLE the frame is the secondary-channel AUX_ADV_IND; the primary PDUs are accounted
    separately in `analyse`.

    Raises:
        UsageError: for an unknown radio or MAC, or a payload outside 1..MTU.
    """
    rp = radio_at(radio, phy_mbps)
    access = idle_access(MacConfig(kind=mac), rp)
    return Airtime(float(rp.airtime_us(payload_bytes)), access.mean_us)


def collision_domain(cfg: SimConfig, domain_robots: int | None = None,
                     all_in_range: bool = False) -> Domain:
    """Return the robots of one collision domain: set by the caller, or from range and arena.

    Raises:
        UsageError: for `domain_robots` outside 1..robots, or both options at once.
    """
    n = cfg.robots
    if domain_robots is not None and all_in_range:
        raise UsageError("--domain-robots and --all-in-range: give one of them, not both")
    if domain_robots is not None:
        if not 1 <= domain_robots <= n:
            raise UsageError(f"--domain-robots: got {domain_robots}; allowed 1..{n} "
                             "(the swarm's robots)")
        return Domain(domain_robots, "set by --domain-robots")
    if all_in_range:
        return Domain(n, "every robot in range of every other (--all-in-range)")
    if cfg.arena.kind == "map":
        return Domain(n, "every robot in range (worst case: the map's size is read only at "
                         "run time); --domain-robots N sets it")
    w, h = cfg.arena.width_m, cfg.arena.height_m
    r = cfg.radio.range_m
    if r >= detmath.hypot(w, h):
        return Domain(n, f"every robot in range: radio.range_m {r:g} m covers the "
                         f"{w:g} m x {h:g} m arena's diagonal")
    k = max(1, min(n, math.ceil(n * math.pi * r * r / (w * h))))
    return Domain(k, f"expected robots in one disk of radio.range_m {r:g} m in the "
                     f"{w:g} m x {h:g} m arena at uniform density; --all-in-range or "
                     "--domain-robots N sets it")


def _utilisation(
    cfg: SimConfig, nd: int, payload_bytes: int, rate_hz: float, phy_mbps: float, channels: int
) -> dict[str, float]:
    """Load over capacity for each constraint of the medium (1.0 = exactly full)."""
    frames_per_s = nd * rate_hz
    mac = cfg.radio.mac_kind
    at = airtime(cfg.radio.profile, mac, payload_bytes, phy_mbps)
    best = MACS[mac].max_throughput
    if cfg.radio.profile != "ble-ext-adv":
        return {"channel": frames_per_s * at.per_frame_us * 1e-6 / (channels * best)}
    primary_us = _ble_primary_us()
    return {
        # every advertiser sends on all three primary channels
        "primary_channel": frames_per_s * primary_us * 1e-6 / best,
        "secondary_channels": frames_per_s * at.frame_us * 1e-6 / (BLE_SECONDARY_CHANNELS * best),
        # one radio receives one packet at a time: the others' events plus its own
        "receiver": frames_per_s * (primary_us + BLE_MAFS_US + at.frame_us) * 1e-6,
    }


def _ble_primary_us() -> float:
    """Airtime of one ADV_EXT_IND, at the BLE profile's PHY header and rate."""
    ble = profile("ble-ext-adv")
    return ble.phy_header_us + BLE_PRIMARY_PDU_BYTES * 8e6 / ble.bit_rate_bps


# The frame of a tick that carries no map state: header (pose) + CRC, every tick, every
# policy (the TFC neighbour table and masking need the pose; issue 12).
BEACON_BYTES = PACKET_OVERHEAD_BYTES
# The largest record a full-state block record can be (FULL encoding: 5 B header + 64 cells);
# the spec's budget floor is exactly a beacon plus one of them.
FULL_RECORD_BYTES = BUDGET_MIN_BYTES - PACKET_OVERHEAD_BYTES
# A digest section holding the Trickle-fired root entry alone.
ROOT_DIGEST_BYTES = DIGEST_COUNT_BYTES + DIGEST_ENTRY_BYTES


def _mix_utilisation(cfg: SimConfig, nd: int, rate: float, phy_mbps: float, channels: int,
                     mix: Sequence[tuple[float, int]]) -> dict[str, float]:
    """Utilisation of a mix of frame sizes, (share of ticks, payload bytes) summing to 1.

    Every constraint is linear in the frames per second at each size, so the mix's load is
    the share-weighted sum of each size's load at the full rate (exact, no mean-size
    rounding).
    """
    out: dict[str, float] = {}
    for share, size in mix:
        for k, v in _utilisation(cfg, nd, size, rate, phy_mbps, channels).items():
            out[k] = out.get(k, 0.0) + share * v
    return out


def _phase(cfg: SimConfig, nd: int, phy_mbps: float, channels: int,
           mix: Sequence[tuple[float, int]], model: str,
           map_bytes_per_frame: float | None = None) -> dict[str, Any]:
    """One phase's figures for one policy: mean frame, bytes per robot, utilisation."""
    rate = cfg.swarm.rate_hz
    util = _mix_utilisation(cfg, nd, rate, phy_mbps, channels, mix)
    mean = 0.0
    for share, size in mix:  # in the mix's order: a float sum, never builtin sum() (0801)
        mean += share * size
    out: dict[str, Any] = {
        "frame_bytes_mean": mean,
        "per_robot_bytes_per_s": mean * rate,
        "utilisation": util,
        "utilisation_max": max(util.values()),
        "model": model,
    }
    if map_bytes_per_frame is not None:
        out["map_bytes_per_frame"] = map_bytes_per_frame
        out["per_robot_map_bytes_per_s"] = map_bytes_per_frame * rate
    return out


def dissemination_load(
    cfg: SimConfig, nd: int, phy_mbps: float = 1.0,
    exploring_bytes: int | None = None,
    auth_trailer_bytes: int | None = None,
) -> dict[str, Any]:
    """Channel load of each dissemination policy, exploring and at consistency (decision 0870).

    Per robot and tick one frame (the pose beacon, 13 B, with whatever map state the policy
    adds); the load counts every frame, beacons included.

    - exploring: deltas fill every frame to `stack.budget_bytes` under every policy (each
      packs its extra records and entries inside the same budget), the verdict's worst case;
      `exploring_bytes` (the mean of a measured trace of the scenario's own policy) replaces
      it for that policy alone;
    - at consistency (every map equal, no delta left, the digest's answer and entry sets
      drained, Trickle at Imax): `paper` sends beacons only; `refresh` adds one full-state
      record every `stack.refresh_every_ticks` ticks (FULL, 69 B: the largest; RLE and MAJ
      records are smaller, so this is an upper bound); `digest` adds a root digest entry
      (8 B) at most once per Imax interval per robot (no Trickle suppression: an upper
      bound; with suppression about k per interval per group of robots in range, the
      `estimate` below).

    Args:
        cfg: the scenario (its `stack.dissemination` is `policy` in the result).
        nd: robots per collision domain.
        phy_mbps: the ESP-NOW PHY rate.
        exploring_bytes: the measured mean frame (whole bytes) of the scenario's policy, or
            None.
        auth_trailer_bytes: the auth trailer every frame carries (None: plain frames).
    """
    budget = min(cfg.stack.budget_bytes, cfg.radio.mtu_bytes)
    channels = cfg.radio.channels
    trailer = auth_trailer_bytes or 0
    beacon = BEACON_BYTES + trailer
    every = cfg.stack.refresh_every_ticks
    imax = cfg.stack_digest.imax_ticks
    k = cfg.stack_digest.k
    refresh_rec = min(FULL_RECORD_BYTES, budget - beacon)
    fires_bound = 1.0 / imax  # root entries per robot per tick, upper bound
    fires_est = min(1.0, k / nd) / imax  # k per interval among the nd robots in range
    consistency = {
        "paper": ([(1.0, beacon)], 0.0, "beacon only (deltas only: nothing left to send)"),
        "refresh": ([(1.0 - 1.0 / every, beacon), (1.0 / every, beacon + refresh_rec)],
                    refresh_rec / every,
                    f"beacon + one full-state record ({refresh_rec} B, FULL: upper bound) "
                    f"every {every} ticks (stack.refresh_every_ticks)"),
        "digest": ([(1.0 - fires_bound, beacon), (fires_bound, beacon + ROOT_DIGEST_BYTES)],
                   fires_bound * ROOT_DIGEST_BYTES,
                   f"beacon + a {ROOT_DIGEST_BYTES} B root digest at most once per Imax = "
                   f"{imax} ticks (stack.digest.imax_ticks; no suppression: upper bound)"),
    }
    missing = set(DISSEMINATIONS) - set(consistency)
    if missing:  # a new policy needs its model here and in decision 0870
        raise NotImplementedError(f"no channel-load model for {sorted(missing)}")
    out: dict[str, Any] = {}
    for name, (mix, map_bytes, model) in consistency.items():
        mine = name == cfg.stack.dissemination and exploring_bytes is not None
        explore = exploring_bytes if mine and exploring_bytes is not None else budget
        out[name] = {
            "exploring": _phase(cfg, nd, phy_mbps, channels, [(1.0, explore)],
                                "the measured mean frame of the packet trace" if mine else
                                f"every frame at the budget ({budget} B): deltas fill it"),
            "consistency": _phase(cfg, nd, phy_mbps, channels, mix, model, map_bytes),
        }
    out["digest"]["consistency"]["root_digests_per_robot_per_tick_bound"] = fires_bound
    out["digest"]["consistency"]["root_digests_per_robot_per_tick_estimate"] = fires_est
    return {
        "policy": cfg.stack.dissemination,
        "beacon_bytes": beacon,
        "policies": out,
    }


def _elf_size(target: Path) -> tuple[int, int, int] | None:
    """(text, data, bss) of an ELF by `xtensa-lx106-elf-size -t`, or None without the tool."""
    try:
        out = subprocess.run(
            ["xtensa-lx106-elf-size", "-t", str(target)],
            capture_output=True,
            text=True,
            check=True,
            timeout=60,
        ).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    lines = [ln.split() for ln in out.strip().splitlines() if ln.strip()]
    total = lines[-1]  # "-t": the last line is the total (text data bss dec hex filename)
    return int(total[0]), int(total[1]), int(total[2])


def firmware_size(root: Path) -> dict[str, Any] | None:
    """Flash and static RAM of the built Xtensa firmware, or None when it is not built.

    The size check (`firmware/tools/size_check.py`) links two images in
    `firmware/build-xtensa/`: `ns_image.elf`, the protocol core, and `ns_robot_image.elf`, the
    robot apps (fixed point, BA-EKF, sensing, TFC, the fused tick) that the core does not
    contain. The robot runs both, so both are measured with `xtensa-lx106-elf-size` and
    summed (text + data in flash; data + bss in static RAM).
    """
    build = root / "firmware" / "build-xtensa"
    parts = [p for p in (build / "ns_image.elf", build / "ns_robot_image.elf") if p.is_file()]
    if not parts or parts[0].name != "ns_image.elf":
        return None
    text = data = bss = 0
    for target in parts:
        got = _elf_size(target)
        if got is None:
            return None
        text, data, bss = text + got[0], data + got[1], bss + got[2]
    flash = text + data
    ram = data + bss
    return {
        "artifact": " + ".join(str(p.relative_to(root)) for p in parts),
        "flash_bytes": flash,
        "static_ram_bytes": ram,
        "flash_limit_bytes": ESP32S3_APP_FLASH_BYTES,
        "static_ram_limit_bytes": ESP32S3_SRAM_BYTES,
        "fits": flash <= ESP32S3_APP_FLASH_BYTES and ram <= ESP32S3_SRAM_BYTES,
    }


def _quantiles(sizes: Sequence[int]) -> dict[str, float]:
    s = sorted(sizes)

    def q(p: float) -> float:
        # nearest-rank quantile: a size that really occurred
        return float(s[min(len(s) - 1, max(0, math.ceil(p * len(s)) - 1))])

    return {"p50": q(0.5), "p95": q(0.95), "max": float(s[-1]), "mean": sum(s) / len(s)}


def analyse(
    cfg: SimConfig,
    packet_sizes: Sequence[int] | None = None,
    phy_mbps: float = 1.0,
    max_utilisation: float = DEFAULT_MAX_UTILISATION,
    firmware_root: Path | None = None,
    domain_robots: int | None = None,
    all_in_range: bool = False,
    auth_trailer_bytes: int | None = None,
) -> dict[str, Any]:
    """Work out whether the scenario's traffic fits its radio; see the module docstring.

    Args:
        cfg: the scenario (its budget may exceed the radio's MTU: that is a "does not fit").
        packet_sizes: measured payload sizes (bytes) from a run's packet trace, or None for
            the worst case of every packet at `budget_bytes`.
        phy_mbps: PHY rate for the ESP-NOW profiles (802.11b: 1, 2, 5.5, 11).
        max_utilisation: the largest load/capacity that counts as fitting.
        firmware_root: repository root to look for a built firmware in (None: skip).
        domain_robots: robots in one collision domain (None: from range and arena).
        all_in_range: every robot in one collision domain (the paper's lab hall).
        auth_trailer_bytes: authenticated frames with this counter + tag (None: plain).

    Returns:
        A JSON-ready dict; `fits` is the verdict and `fails` lists what does not fit, each
        cause with the assumption it rests on.
    """
    radio = cfg.radio.profile
    mac = cfg.radio.mac_kind
    mtu = cfg.radio.mtu_bytes
    n = cfg.robots
    rate = cfg.swarm.rate_hz
    channels = cfg.radio.channels
    domain = collision_domain(cfg, domain_robots, all_in_range)
    nd = domain.robots
    if packet_sizes:
        sizes = _quantiles(packet_sizes)
        size_source = "measured"
        over_mtu = sum(1 for s in packet_sizes if s > mtu) / len(packet_sizes)
    else:
        b = float(cfg.stack.budget_bytes)
        sizes = {"p50": b, "p95": b, "max": b, "mean": b}
        size_source = "worst case: every packet at budget_bytes"
        over_mtu = 0.0 if b <= mtu else 1.0
    payload = sizes["mean"]
    # A frame carries whole bytes: the airtime of a mean size is that of its ceiling.
    frame_bytes = min(mtu, max(1, math.ceil(payload)))
    at = airtime(radio, mac, frame_bytes, phy_mbps)
    util = _utilisation(cfg, nd, frame_bytes, rate, phy_mbps, channels)
    worst = max(util.values())
    channel_fits = worst <= max_utilisation
    sized = f"packets {size_source}"
    fails: list[str] = []
    if sizes["max"] > mtu:
        fails.append(f"packets up to {sizes['max']:.0f} B exceed the {mtu} B MTU of {radio} "
                     f"({sized})")
    if not channel_fits:
        which = max(util, key=lambda k: util[k])
        fails.append(f"{which} utilisation {worst:.1%} exceeds {max_utilisation:.0%} of capacity "
                     f"({nd} robots per collision domain: {domain.source}; {sized})")
    auth = None
    floor = BUDGET_MIN_BYTES
    if auth_trailer_bytes is not None:
        auth, floor = _auth(cfg.stack.budget_bytes, rate, auth_trailer_bytes)
        if cfg.stack.budget_bytes < floor:
            fails.append(f"budget {cfg.stack.budget_bytes} B is below the {floor} B floor with "
                         f"auth ({BUDGET_MIN_BYTES} B + {auth_trailer_bytes} B counter and tag)")
    fw = firmware_size(firmware_root) if firmware_root is not None else None
    if fw is not None and not fw["fits"]:
        fails.append("firmware flash or static RAM exceeds the ESP32-S3 (built image, "
                     "firmware/build-xtensa)")

    # What would make it fit: each knob alone, the others held.
    per_unit_rate = worst / rate  # utilisation is linear in the rate
    max_rate = max_utilisation / per_unit_rate if per_unit_rate > 0 else math.inf
    suggestions: dict[str, Any] = {
        "max_rate_hz": round(max_rate, 3),
        "max_rate_hz_whole": math.floor(max_rate),
        "max_packet_bytes": _max_payload(cfg, nd, rate, phy_mbps, channels, max_utilisation),
        "packet_floor_bytes": floor,
        "channels_needed": math.ceil(worst / max_utilisation - 1e-12) if worst > 0 else 1,
    }
    if radio.startswith("espnow"):
        fit_rates = [
            r
            for r in WIFI_B_RATES_MBPS
            if max(_utilisation(cfg, nd, frame_bytes, rate, r, channels).values())
            <= max_utilisation
        ]
        suggestions["min_phy_mbps"] = fit_rates[0] if fit_rates else None
    advice = _advice(cfg, channel_fits, not fails, sizes["max"] > mtu, suggestions,
                     max_utilisation)

    rep: dict[str, Any] = {
        "scenario": cfg.name,
        **provenance(cfg.stack.impl),
        "radio": radio,
        "mac": mac,
        "fits": not fails,
        "fails": fails,
        "robots": n,
        "collision_domain_robots": nd,
        "collision_domain_source": domain.source,
        "rate_hz": rate,
        "phy_mbps": phy_mbps if radio.startswith("espnow") else None,
        "channels": channels,
        "mtu_bytes": mtu,
        "budget_bytes": cfg.stack.budget_bytes,
        "packet_bytes": sizes,
        "packet_size_source": size_source,
        "share_over_mtu": over_mtu,
        "frame_airtime_us": at.frame_us,
        "access_overhead_us": at.access_us,
        "per_frame_us": at.per_frame_us,
        "per_robot_bytes_per_s": payload * rate,
        "per_robot_airtime_share": rate * at.per_frame_us * 1e-6,
        "offered_frames_per_s": nd * rate,
        "capacity_frames_per_s": (
            channels * MACS[mac].max_throughput * 1e6 / at.per_frame_us
            if radio != "ble-ext-adv"
            else None
        ),
        "utilisation": util,
        "utilisation_max": worst,
        "max_utilisation": max_utilisation,
        "deferred_share": min(1.0, util.get("channel", util.get("receiver", worst))),
        "firmware": fw,
        "suggestions": suggestions,
        "advice": advice,
        "assumptions": _assumptions(cfg, phy_mbps, domain, max_utilisation),
    }
    if auth is not None:
        rep["auth"] = auth
    rep["dissemination"] = dissemination_load(
        cfg, nd, phy_mbps, frame_bytes if packet_sizes else None, auth_trailer_bytes)
    return rep


def _max_payload(
    cfg: SimConfig, nd: int, rate: float, phy_mbps: float, channels: int, max_util: float
) -> int:
    """Largest payload (bytes) that fits at `rate`, or 0 if none does."""
    lo, hi = 0, cfg.radio.mtu_bytes
    if max(_utilisation(cfg, nd, 1, rate, phy_mbps, channels).values()) > max_util:
        return 0
    while lo < hi:  # utilisation grows with the payload: bisect on whole bytes
        mid = (lo + hi + 1) // 2
        if max(_utilisation(cfg, nd, mid, rate, phy_mbps, channels).values()) <= max_util:
            lo = mid
        else:
            hi = mid - 1
    return lo


def _advice(cfg: SimConfig, channel_fits: bool, fits: bool, over_mtu: bool, s: dict[str, Any],
            max_util: float) -> list[str]:
    """List what would make it fit; for a fit, the headroom (never on a failure)."""
    out: list[str] = []
    if over_mtu:
        out.append(f"lower stack.budget_bytes (--budget) to at most {cfg.radio.mtu_bytes} B, or "
                   "choose a radio with a larger MTU")
    if cfg.stack.budget_bytes < s["packet_floor_bytes"]:
        out.append(f"raise stack.budget_bytes (--budget) to at least {s['packet_floor_bytes']} B")
    if fits:
        out.append(f"headroom: the rate could rise to {s['max_rate_hz']:.2f} Hz before the "
                   f"busiest constraint reaches {max_util:.0%} of capacity")
        return out
    if channel_fits:
        return out
    out.append(
        f"lower the tick rate to {s['max_rate_hz_whole']} Hz "
        f"(from {cfg.swarm.rate_hz:g} Hz; the exact limit is {s['max_rate_hz']:.2f} Hz)"
    )
    mp = s["max_packet_bytes"]
    if mp >= s["packet_floor_bytes"]:
        out.append(f"or shrink packets to at most {mp} B")
    elif mp == 0:
        out.append("shrinking packets alone cannot fit: at this rate even 1 B packets exceed "
                   f"{max_util:.0%} of capacity")
    else:
        out.append(
            f"shrinking packets alone cannot fit: it would need <= {mp} B, below the "
            f"{s['packet_floor_bytes']} B floor (header + CRC + one FULL record"
            + (", counter and tag)" if s["packet_floor_bytes"] > BUDGET_MIN_BYTES else ")")
        )
    if s.get("min_phy_mbps"):
        out.append(f"or raise the 802.11b PHY rate to {s['min_phy_mbps']:g} Mbps")
    out.append(
        f"or split the swarm over {s['channels_needed']} channels (robots on different "
        "channels do not hear each other: it needs a channel schedule)"
    )
    return out


_COMMON = [
    "one broadcast frame per robot per tick",
    "robots within range share one collision domain",
    "broadcasts are not acknowledged (no SIFS/ACK)",
    "deferred share = min(1, utilisation) (arrivals see time averages)",
]


def _assumptions(cfg: SimConfig, phy_mbps: float, domain: Domain,
                 max_util: float) -> list[str]:
    """List the model's assumptions, with the engine's figures for this radio and MAC."""
    rp = radio_at(cfg.radio.profile, phy_mbps)
    mac = cfg.radio.mac_kind
    acc = idle_access(MacConfig(kind=mac), rp)
    out = [
        *_COMMON,
        f"collision domain {domain.robots} robots: {domain.source}",
        f"fits at <= {max_util:.0%} of capacity (--max-utilisation; the default "
        f"{DEFAULT_MAX_UTILISATION:.0%} stays below saturation, decision 0853)",
        f"{rp.name} (engine profile, docs/decisions/0202-airtime-formula.md): PHY header "
        f"{rp.phy_header_us} us, {rp.mac_overhead_bytes} B MAC overhead, "
        f"{8e6 / rp.bit_rate_bps:g} us per byte",
        f"{mac} (engine MAC defaults, docs/decisions/0200-mac-timings.md): mean access on an "
        f"idle medium {acc.mean_us:g} us per frame (at most {acc.max_us} us)",
    ]
    best = MACS[mac].max_throughput
    if best < 1.0:
        out.append(f"{mac} does not sense the carrier: capacity {best:.4f} of each channel")
    if rp.name == "ble-ext-adv":
        out += [
            f"ADV_EXT_IND {_ble_primary_us():g} us on each of 3 primary channels",
            f"AUX_ADV_IND on one of {BLE_SECONDARY_CHANNELS} secondary channels, >= "
            f"{BLE_MAFS_US:g} us after the primary",
            "one radio receives one event at a time (receiver duty)",
        ]
    return out


def _auth(budget: int, rate_hz: float, trailer_bytes: int) -> tuple[dict[str, Any], int]:
    """Return the authenticated mode's figures (docs/auth.md) and the budget floor it needs.

    A sealed frame keeps the wire budget (so airtime and utilisation do not change) and its
    records get `trailer_bytes` (counter + tag) fewer; the smallest budget that still fits
    one FULL record grows by the same amount.
    """
    overhead = PACKET_OVERHEAD_BYTES  # header + CRC
    floor = BUDGET_MIN_BYTES + trailer_bytes
    plain_records = budget - overhead
    auth_records = budget - overhead - trailer_bytes
    return {
        "trailer_bytes": trailer_bytes,
        "record_bytes_plain": plain_records,
        "record_bytes_auth": auth_records,
        "record_bytes_lost_share": trailer_bytes / plain_records if plain_records > 0 else 1.0,
        "min_budget_bytes": floor,
        "per_robot_auth_bytes_per_s": trailer_bytes * rate_hz,
    }, floor


def _format_dissemination(rep: dict[str, Any]) -> list[str]:
    """Format the per-policy table: exploring and at consistency, beacons included (0870)."""
    d = rep.get("dissemination")
    if d is None:
        return []
    lines = [f"  channel load per dissemination policy, beacons ({d['beacon_bytes']} B, every "
             f"tick) included, {rep['collision_domain_robots']} robots per collision domain:",
             f"    {'policy':9} {'exploring':>9} {'load':>7}   {'consistent':>10} "
             f"{'beyond beacon':>14} {'load':>7}",
             f"    {'':9} {'B/frame':>9} {'':>7}   {'B/frame':>10} {'B/s per robot':>14}"]
    for name, ph in d["policies"].items():
        e, c = ph["exploring"], ph["consistency"]
        mark = "*" if name == d["policy"] else " "
        lines.append(
            f"   {mark}{name:9} {e['frame_bytes_mean']:9.1f} {e['utilisation_max']:7.1%}   "
            f"{c['frame_bytes_mean']:10.2f} {c['per_robot_map_bytes_per_s']:14.1f} "
            f"{c['utilisation_max']:7.1%}")
    lines.append(f"    * the scenario's stack.dissemination; consistent: every map equal, "
                 f"Trickle at Imax: {d['policies'][d['policy']]['consistency']['model']}")
    return lines


def format_text(rep: dict[str, Any]) -> str:
    """Human-readable budget report."""
    p = rep["packet_bytes"]
    lines = [
        f"budget: scenario {rep['scenario']}, radio {rep['radio']}, {rep['robots']} robots "
        f"at {rep['rate_hz']:g} Hz",
        f"  collision domain: {rep['collision_domain_robots']} robots "
        f"({rep['collision_domain_source']})",
        f"  packet bytes ({rep['packet_size_source']}): p50 {p['p50']:.0f}, p95 {p['p95']:.0f}, "
        f"max {p['max']:.0f} vs MTU {rep['mtu_bytes']}",
        f"  per frame: {rep['frame_airtime_us']:.1f} us on air"
        f" + {rep['access_overhead_us']:.1f} us access = {rep['per_frame_us']:.1f} us",
        f"  per robot: {rep['per_robot_bytes_per_s']:.0f} B/s, "
        f"{rep['per_robot_airtime_share']:.2%} of the medium",
    ]
    for k, v in rep["utilisation"].items():
        lines.append(f"  {k} utilisation: {v:.1%} of capacity (fits at <= "
                     f"{rep['max_utilisation']:.0%})")
    if rep["capacity_frames_per_s"] is not None:
        lines.append(
            f"  offered {rep['offered_frames_per_s']:.0f} frames/s vs capacity "
            f"{rep['capacity_frames_per_s']:.1f} frames/s"
        )
    lines.append(f"  ticks whose packet is deferred: {rep['deferred_share']:.1%} (model)")
    if rep.get("deferred_share_measured") is not None:
        lines.append(f"  ticks whose packet was deferred in the trace: "
                     f"{rep['deferred_share_measured']:.1%}")
    if "auth" in rep:
        a = rep["auth"]
        lines.append(
            f"  auth: {a['trailer_bytes']} B counter + tag per frame: record bytes "
            f"{a['record_bytes_plain']} -> {a['record_bytes_auth']} "
            f"(-{a['record_bytes_lost_share']:.1%}), budget floor {a['min_budget_bytes']} B"
        )
    lines.extend(_format_dissemination(rep))
    fw = rep["firmware"]
    if fw is None:
        lines.append(
            "  firmware: not built (no firmware/build-xtensa/ns_image.elf); size not checked"
        )
    else:
        lines.append(
            f"  firmware {fw['artifact']}: flash {fw['flash_bytes']} B of "
            f"{fw['flash_limit_bytes']}, static RAM {fw['static_ram_bytes']} B of "
            f"{fw['static_ram_limit_bytes']}"
        )
    if rep["fits"]:
        lines.append(f"FITS: {rep['utilisation_max']:.1%} of capacity at most, <= "
                     f"{rep['max_utilisation']:.0%} ({rep['collision_domain_robots']} robots per "
                     f"collision domain; packets {rep['packet_size_source']})")
    else:
        lines.append("DOES NOT FIT: " + "; ".join(rep["fails"]))
    lines.extend("  " + a for a in rep["advice"])
    return "\n".join(lines)
