"""Tabular formats: Parquet and CSV copies of the run's tables with WGS84 ``lat_deg``/``lon_deg``.

The CSVs are ``pandas.DataFrame.to_csv(index=False, float_format="%.10g")`` byte for byte;
:func:`csv_text` formats them about 3x faster (one list comprehension per column instead of
pandas' per-value formatter), falling back to pandas for any column it does not handle.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np

from usvswarm.export.geodesy import iso, lonlat
from usvswarm.fileio import write_bytes

FLOAT_FORMAT = "%.10g"
_PLAIN = re.compile(r"[^,\"\r\n]*\Z")  # CSV fields that need no quoting


def geo_table(run, name: str):
    """Table ``name`` (``"traj"`` or ``"path"``) plus ``lat_deg``/``lon_deg`` (NaN where x/y
    are not finite); as is without georef. Built once per run (CSV and Parquet share it)."""
    return run.memo(("geo_table", name), lambda: _geo_table(run, getattr(run, name)))


def _geo_table(run, df):
    df = df.copy()
    if run.georef is not None:
        xy = df[["x_m", "y_m"]].to_numpy(float)
        ok = np.isfinite(xy).all(axis=1)
        lat = np.full(len(df), np.nan)
        lon = np.full(len(df), np.nan)
        if ok.any():
            lo, la = lonlat(run.georef, xy[ok])
            lon[ok], lat[ok] = lo, la
        df["lat_deg"] = lat
        df["lon_deg"] = lon
    return df


def _column_text(values: np.ndarray) -> list[str] | None:
    """CSV fields of one column as pandas writes them, or None if pandas must do it."""
    kind = values.dtype.kind
    if kind == "f":
        out = [FLOAT_FORMAT % v for v in values.tolist()]
        for i in np.flatnonzero(np.isnan(values)).tolist():
            out[i] = ""
        return out
    if kind in "iub":
        return [str(v) for v in values.tolist()]
    return None


def csv_text(df) -> str:
    """``df.to_csv(index=False, float_format=FLOAT_FORMAT)``, faster for numeric/bool frames."""
    names = [str(c) for c in df.columns]
    cols = []
    if len(df.columns) == len(set(names)) and all(_PLAIN.match(n) for n in names) \
            and len(df.columns) > 1:
        for c in df.columns:
            col = _column_text(df[c].to_numpy())
            if col is None:
                break
            cols.append(col)
    if len(cols) != len(df.columns):
        return df.to_csv(index=False, float_format=FLOAT_FORMAT)
    return ",".join(names) + "\n" + "".join([",".join(row) + "\n" for row in zip(*cols)])


def write_parquet(run, st, opt, out: Path) -> list[Path]:
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(geo_table(run, "traj"), preserve_index=False)
    table = table.replace_schema_metadata({
        **(table.schema.metadata or {}),
        b"usvswarm.georef": json.dumps(run.plan["map"]["georef"]).encode(),
        b"usvswarm.start_time_utc": iso(st.start, 0.0).encode(),
    })
    buf = pa.BufferOutputStream()
    pq.write_table(table, buf)
    return [write_bytes(out / "trajectories.parquet", buf.getvalue().to_pybytes())]


def write_csv(run, st, opt, out: Path) -> list[Path]:
    files = []
    for name, table in (("trajectories_wgs84.csv", "traj"), ("path_wgs84.csv", "path")):
        files.append(write_bytes(out / name, csv_text(geo_table(run, table))))
    return files
