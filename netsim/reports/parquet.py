"""Parquet output files that say which netsim and which stack wrote them.

Every Parquet file netsim writes (a run's timeseries and packet trace, a sweep's per-run rows)
goes through `write_parquet_atomic`, which adds `netsim_version` and `stack` to the file's
key-value metadata (pyarrow schema metadata, beside pandas' own), so a file found on its own
still tells where it came from (decision 0800).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from netsim import provenance

#: The value of the `stack` key when no protocol stack took part (e.g. the channel runner).
NO_STACK = "none"


def file_metadata(stack: str | None) -> dict[bytes, bytes]:
    """Return the key-value pairs netsim adds to a Parquet file's schema metadata."""
    return {
        k.encode(): (NO_STACK if v is None else v).encode()
        for k, v in provenance(stack).items()
    }


def write_parquet_atomic(
    df: Any, path: Path, stack: str | None, *, durable: bool = False, schema: Any = None
) -> None:
    """Write `df` (no index) to `path` with netsim's metadata; temp file + rename.

    The file is either complete or absent, also after a kill. The temp file is
    `.<stem>.<pid>.tmp` beside `path` (a sweep removes stale ones on resume).

    Args:
        df: the pandas DataFrame.
        path: the final file.
        stack: "python" or "firmware" (None: no protocol stack; written as "none").
        durable: fsync the file before the rename (a sweep's rows survive a power cut).
        schema: a pyarrow schema the columns are converted to (None: inferred); a sweep
            gives one so that a value missing in one run is a typed null, not Arrow's null
            type, and every part file of the sweep has the same schema.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(df, preserve_index=False, schema=schema)
    meta = dict(table.schema.metadata or {})
    meta.update(file_metadata(stack))
    table = table.replace_schema_metadata(meta)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp")
    pq.write_table(table, tmp)
    if durable:
        with tmp.open("rb") as fh:  # on disk before the rename makes it visible
            os.fsync(fh.fileno())
    os.replace(tmp, path)
