"""Map metres <-> WGS84 lon/lat, MOOS local UTM, and UTC time stamps of run times.

The map frame is the run's local transverse Mercator (:class:`~usvswarm.maps.grid.GeoReference`).
MOOS-IvP's ``CMOOSGeodesy::LatLong2LocalUTM`` frame is UTM minus the origin's UTM
coordinates in the origin's zone (see the :mod:`usvswarm.export` docstring).
"""

from __future__ import annotations

import datetime as _dt
import functools

import numpy as np

from usvswarm.maps.grid import GeoReference

_EPOCH = _dt.datetime(1970, 1, 1, tzinfo=_dt.UTC)


def utm_zone(lat_deg: float, lon_deg: float) -> int:
    """WGS84 UTM zone number, with the Norway (32V) and Svalbard exceptions (as MOOS LLtoUTM)."""
    lon = (lon_deg + 180.0) % 360.0 - 180.0
    zone = int((lon + 180.0) // 6.0) + 1
    if 56.0 <= lat_deg < 64.0 and 3.0 <= lon < 12.0:
        zone = 32
    if 72.0 <= lat_deg < 84.0:
        for lo, hi, z in ((0.0, 9.0, 31), (9.0, 21.0, 33), (21.0, 33.0, 35), (33.0, 42.0, 37)):
            if lo <= lon < hi:
                zone = z
    return min(zone, 60)


@functools.lru_cache(maxsize=8)
def _utm_transformer(lat0_deg: float, lon0_deg: float):
    """PROJ transformer WGS84 -> UTM of the origin's zone (built once per origin: ~40 ms)."""
    from pyproj import Transformer

    south = " +south" if lat0_deg < 0 else ""
    crs = f"+proj=utm +zone={utm_zone(lat0_deg, lon0_deg)}{south} +ellps=WGS84 +units=m +no_defs"
    return Transformer.from_crs("EPSG:4326", crs, always_xy=True)


def moos_local_xy(lon_deg, lat_deg, lat_origin_deg: float, lon_origin_deg: float):
    """MOOS-IvP local coordinates (m): ``UTM(lat, lon) - UTM(origin)`` in the origin's zone.

    Implements ``CMOOSGeodesy::LatLong2LocalUTM`` (x = metres east, y = metres north).
    """
    tr = _utm_transformer(lat_origin_deg, lon_origin_deg)
    e0, n0 = tr.transform(lon_origin_deg, lat_origin_deg)
    e, n = tr.transform(np.asarray(lon_deg, float), np.asarray(lat_deg, float))
    return np.asarray(e) - e0, np.asarray(n) - n0


def lonlat(georef: GeoReference, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Map metres (K, 2) -> (lon (K,), lat (K,)) degrees, one vectorised PROJ call."""
    lon, lat = georef.xy_to_lonlat(xy[:, 0], xy[:, 1])
    return np.atleast_1d(lon), np.atleast_1d(lat)


def iso(start: _dt.datetime, t_s: float) -> str:
    """``start + t`` as ISO-8601 UTC, millisecond resolution, ``Z`` suffix."""
    t = start + _dt.timedelta(seconds=float(t_s))
    return t.isoformat(timespec="milliseconds").replace("+00:00", "Z")


def iso_times(start: _dt.datetime, t_s) -> list[str]:
    """:func:`iso` of every time in ``t_s`` (s), vectorised, with the same rounding.

    ``timedelta(seconds=t)`` rounds to whole microseconds (half to even) the integer and
    fractional parts of ``t`` separately; ``isoformat(timespec="milliseconds")`` then drops
    the sub-millisecond digits of the datetime (floor). Times outside years 1-9999 fall back
    to :func:`iso` (which raises as ``datetime`` does).
    """
    t = np.asarray(t_s, float).ravel()
    if t.size == 0:
        return []
    whole = np.trunc(t)
    if not (np.isfinite(t).all() and np.abs(whole).max() < 2.5e11):  # ~7900 years
        return [iso(start, v) for v in t.tolist()]
    us = whole.astype(np.int64) * 1_000_000 + np.rint((t - whole) * 1e6).astype(np.int64)
    s0 = start - _EPOCH
    us = us + ((s0.days * 86_400 + s0.seconds) * 1_000_000 + s0.microseconds)
    ms = np.floor_divide(us, 1000).astype("datetime64[ms]")
    lo, hi = np.datetime64("0001-01-01", "ms"), np.datetime64("9999-12-31T23:59:59.999", "ms")
    if ms.min() < lo or ms.max() > hi:
        return [iso(start, v) for v in t.tolist()]
    text = np.datetime_as_string(ms, unit="ms")
    return [s + "Z" for s in text.tolist()]
