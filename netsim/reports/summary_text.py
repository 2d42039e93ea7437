"""A run's summary as an aligned text table: rounded values, units, and no bare `None`.

`summary.json` keeps every number at full precision and a missing value as null; this is the
human view `netsim run` prints. A missing value says why (the summary's own reason key when it
has one), and the delivered count says why it may exceed the sent count.
"""

from __future__ import annotations

import math
from typing import Any

#: (key, label, unit, decimals or None for an integer, reason key or fixed text when missing)
ROWS: tuple[tuple[str, str, str, int | None, str], ...] = (
    ("iou", "IoU (mean over robots)", "", 3, ""),
    ("tfrr", "TFRR (thin features)", "", 3, ""),
    ("coverage", "coverage (mean)", "", 3, ""),
    ("disagreement_final", "cells that differ at the end", "cells", None, ""),
    ("consensus_time_s", "consensus time", "s", 2, "consensus_reason"),
    ("state_consensus_time_s", "state consensus time", "s", 2, "state_consensus_reason"),
    ("consensus_lower_bound_s", "consensus lower bound", "s", 2, "consensus_bound_note"),
    ("measured_B_s", "measured B (contact window)", "s", 2,
     "=no window in which the contacts connect every robot"),
    ("update_latency_p95_s", "update latency p95", "s", 3, "update_latency_reason"),
    ("update_latency_bound_p95_s", "update latency bound p95", "s", 3,
     "update_latency_bound_reason"),
    ("packet_bytes_p50", "packet size p50", "B", 0, "=no packet sent"),
    ("packet_bytes_p95", "packet size p95", "B", 0, "=no packet sent"),
    ("packet_bytes_max", "packet size max", "B", None, "=no packet sent"),
    ("packets_sent", "frames sent", "frames", None, ""),
    ("packets_delivered", "receptions delivered", "receptions", None, ""),
    ("collisions", "receptions lost to collisions", "receptions", None, ""),
)

DELIVERED_NOTE = (
    "receptions count each frame once per robot that received it (a broadcast reaches every "
    "robot in range), so they can exceed the frames sent"
)


def _value(v: Any, decimals: int | None) -> str:
    if isinstance(v, bool):
        return str(v).lower()
    if decimals is None and isinstance(v, (int, float)):
        return f"{int(v):,}"
    if isinstance(v, float) and math.isfinite(v):
        return f"{v:,.{decimals}f}"
    return str(v)


def _missing(s: dict[str, Any], why: str) -> str:
    if why.startswith("="):
        return f"none: {why[1:]}"
    reason = s.get(why) if why else None
    return f"none: {reason}" if reason else "none (not measured in this run)"


def format_summary(s: dict[str, Any], name: str, every_key: bool = False) -> str:
    """Return the summary as lines: a head line, then `label  value unit` aligned.

    With `every_key`, the keys the table does not show follow, one `key: value` each
    (4 significant digits; a missing value as "none").
    """
    head = (f"run: {name}, {s.get('robots')} robots, {_value(s.get('sim_s'), 1)} sim-s in "
            f"{_value(s.get('wall_s'), 1)} s wall")
    rtf = s.get("real_time_factor")
    if isinstance(rtf, (int, float)):
        head += f" ({rtf:.1f}x real time)"
    rows = []
    for key, label, unit, decimals, why in ROWS:
        if key not in s:
            continue
        v = s[key]
        text = _missing(s, why) if v is None else f"{_value(v, decimals)} {unit}".rstrip()
        rows.append((f"{label} ({key})", text))
    width = max(len(a) for a, _ in rows) if rows else 0
    lines = [head] + [f"  {a:<{width}}  {b}" for a, b in rows]
    sent, delivered = s.get("packets_sent"), s.get("packets_delivered")
    if isinstance(sent, int) and isinstance(delivered, int) and delivered > sent:
        lines.append(f"  note: {DELIVERED_NOTE}")
    if every_key:
        shown = {key for key, *_ in ROWS}
        lines.append("  every other figure:")
        for key in sorted(set(s) - shown):
            v = s[key]
            text = ("none" if v is None else f"{v:.4g}" if isinstance(v, float)
                    else _value(v, None) if isinstance(v, int) and not isinstance(v, bool)
                    else str(v))
            lines.append(f"    {key}: {text}")
    return "\n".join(lines)
