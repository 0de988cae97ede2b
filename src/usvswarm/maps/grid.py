"""GridMap: a georeferenced binary land/water grid in a local east-north frame.

Frame convention (used everywhere in usvswarm):

* ``land[row, col]`` is True on land; row 0 is the **north** edge.
* The map frame has x east, y north, in metres, origin at the south-west corner of the
  grid, so cell ``(row, col)`` has its centre at
  ``((col + 0.5) * res, (H - row - 0.5) * res)``.
* Image pixels ``(col, row)`` (as in the paper's Table 1) map to the same cell centre.
* The geographic reference is a local transverse Mercator projection centred on the map
  centre (``lat0_deg``, ``lon0_deg``), with false easting/northing so that projected
  coordinates *are* map-frame metres.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from usvswarm.errors import MapError

#: Row and column offsets of a cell and its 8 neighbours (``clearance_at_xy``).
_NEIGHBOUR_DR = np.repeat(np.arange(-1, 2), 3)
_NEIGHBOUR_DC = np.tile(np.arange(-1, 2), 3)
_CLEARANCE_CHUNK = 1024

@dataclass(frozen=True)
class GeoReference:
    """Where a map sits on the Earth: a local transverse Mercator centred on the map.

    ``lat0_deg``/``lon0_deg`` are the WGS84 coordinates of the map centre, which has map
    coordinates ``(x0_m, y0_m)`` (half the map's width and height).
    """

    lat0_deg: float
    lon0_deg: float
    x0_m: float
    y0_m: float

    @property
    def proj4(self) -> str:
        """PROJ string of the map frame (metres, x east, y north)."""
        return (
            f"+proj=tmerc +lat_0={self.lat0_deg!r} +lon_0={self.lon0_deg!r} +k=1 "
            f"+x_0={self.x0_m!r} +y_0={self.y0_m!r} +ellps=WGS84 +units=m +no_defs"
        )

    def _transformers(self):
        from pyproj import Transformer

        fwd = Transformer.from_crs("EPSG:4326", self.proj4, always_xy=True)
        inv = Transformer.from_crs(self.proj4, "EPSG:4326", always_xy=True)
        return fwd, inv

    def lonlat_to_xy(self, lon, lat):
        """WGS84 degrees -> map-frame metres (vectorised)."""
        fwd, _ = _cached_transformers(self)
        x, y = fwd.transform(np.asarray(lon, float), np.asarray(lat, float))
        return np.asarray(x), np.asarray(y)

    def xy_to_lonlat(self, x, y):
        """Map-frame metres -> WGS84 degrees (lon, lat), vectorised."""
        _, inv = _cached_transformers(self)
        lon, lat = inv.transform(np.asarray(x, float), np.asarray(y, float))
        return np.asarray(lon), np.asarray(lat)


_TRANSFORMERS: dict = {}


def _cached_transformers(ref: GeoReference):
    key = (ref.lat0_deg, ref.lon0_deg, ref.x0_m, ref.y0_m)
    if key not in _TRANSFORMERS:
        _TRANSFORMERS[key] = ref._transformers()
    return _TRANSFORMERS[key]


@dataclass(frozen=True, eq=False)
class GridMap:
    """A binary land mask with its cell size (m) and optional geographic reference.

    >>> import numpy as np
    >>> g = GridMap(np.zeros((4, 5), bool), resolution_m=2.0)
    >>> g.cell_center(0, 0)
    (1.0, 7.0)
    >>> g.xy_to_cell(1.0, 7.0)
    (0, 0)
    """

    land: np.ndarray
    resolution_m: float
    georef: GeoReference | None = None
    name: str = "map"
    attribution: str = ""
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self):
        land = np.asarray(self.land)
        if land.ndim != 2 or land.shape[0] < 1 or land.shape[1] < 1:
            raise MapError(f"land mask must be a non-empty 2-D array, got shape {land.shape}")
        res = float(self.resolution_m)
        if not np.isfinite(res) or res <= 0:
            raise MapError(f"resolution must be a positive number of metres, got {self.resolution_m!r}")
        object.__setattr__(self, "land", np.ascontiguousarray(land.astype(bool)))
        object.__setattr__(self, "resolution_m", res)

    # -- shape -------------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int]:
        return self.land.shape

    @property
    def height(self) -> int:
        return self.land.shape[0]

    @property
    def width(self) -> int:
        return self.land.shape[1]

    @property
    def extent_m(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) in metres, for ``imshow(extent=...)``."""
        return (0.0, self.width * self.resolution_m, 0.0, self.height * self.resolution_m)

    # -- conversions -------------------------------------------------------------------
    def cell_center(self, row, col):
        """Centre (x, y) in metres of cell(s) (row, col)."""
        r = np.asarray(row, float)
        c = np.asarray(col, float)
        x = (c + 0.5) * self.resolution_m
        y = (self.height - r - 0.5) * self.resolution_m
        if x.ndim == 0:
            return float(x), float(y)
        return x, y

    def cells_to_xy(self, cells) -> np.ndarray:
        """(K, 2) [row, col] integer cells -> (K, 2) [x, y] metres."""
        cells = np.asarray(cells).reshape(-1, 2)
        x, y = self.cell_center(cells[:, 0], cells[:, 1])
        return np.column_stack([x, y])

    def xy_to_cell(self, x, y):
        """Cell (row, col) containing point(s) (x, y) in metres (may be off the map)."""
        col = np.floor(np.asarray(x, float) / self.resolution_m).astype(int)
        row = (self.height - 1 - np.floor(np.asarray(y, float) / self.resolution_m)).astype(int)
        if col.ndim == 0:
            return int(row), int(col)
        return row, col

    def px_to_xy(self, col, row):
        """Image pixel (col, row), y down as in the paper's Table 1 -> cell centre (m)."""
        return self.cell_center(row, col)

    def in_bounds(self, row, col):
        r = np.asarray(row)
        c = np.asarray(col)
        return (r >= 0) & (r < self.height) & (c >= 0) & (c < self.width)

    def contains_xy(self, x, y):
        """True where (x, y) in metres lies inside the map's rectangle."""
        x = np.asarray(x, float)
        y = np.asarray(y, float)
        w, h = self.width * self.resolution_m, self.height * self.resolution_m
        return (x >= 0) & (x < w) & (y >= 0) & (y < h)

    def is_land_xy(self, x, y):
        """True where (x, y) is on a land cell (points off the map count as land)."""
        row, col = self.xy_to_cell(x, y)
        row = np.atleast_1d(row)
        col = np.atleast_1d(col)
        inside = self.in_bounds(row, col)
        out = np.ones(row.shape, bool)
        out[inside] = self.land[row[inside], col[inside]]
        return out if np.ndim(x) else bool(out[0])

    def lonlat_to_xy(self, lon, lat):
        return self._require_georef().lonlat_to_xy(lon, lat)

    def xy_to_lonlat(self, x, y):
        return self._require_georef().xy_to_lonlat(x, y)

    def _require_georef(self) -> GeoReference:
        if self.georef is None:
            raise MapError(f"map {self.name!r} has no geographic reference (lat/lon unavailable)")
        return self.georef

    # -- derived fields (cached) -------------------------------------------------------
    @cached_property
    def _edt(self):
        from scipy import ndimage

        water = ~self.land
        if not self.land.any():
            dist = np.full(self.shape, np.inf)
            idx = np.full((2,) + self.shape, -1, dtype=np.int64)
            return dist, idx
        dist, idx = ndimage.distance_transform_edt(water, return_indices=True)
        return dist * self.resolution_m, idx.astype(np.int64)

    @property
    def clearance_m(self) -> np.ndarray:
        """(H, W) distance (m) from each cell centre to the nearest land cell centre.

        Zero on land; ``inf`` everywhere if the map has no land.
        """
        return self._edt[0]

    @property
    def nearest_land_index(self) -> np.ndarray:
        """(2, H, W) [row, col] of the nearest land cell of each cell (-1 if no land)."""
        return self._edt[1]

    def clearance_at_xy(self, x, y) -> np.ndarray:
        """Exact distance (m) from point(s) to the nearest land cell centre.

        Uses the nearest-land index of the point's cell and its 8 neighbours, so it is
        exact to within a fraction of a cell; points off the map get 0.
        """
        x = np.atleast_1d(np.asarray(x, float))
        y = np.atleast_1d(np.asarray(y, float))
        if not self.land.any():
            return np.full(x.shape, np.inf)
        row, col = self.xy_to_cell(x, y)
        row, col = np.atleast_1d(row), np.atleast_1d(col)
        h, w = self.land.shape
        idx = self.nearest_land_index
        best = np.empty(x.shape)
        bx, by, bb = x.reshape(-1), y.reshape(-1), best.reshape(-1)
        br, bc = row.reshape(-1), col.reshape(-1)
        for k0 in range(0, bx.size, _CLEARANCE_CHUNK):  # chunks of points, for the cache
            k = slice(k0, k0 + _CLEARANCE_CHUNK)
            # the point's cell and its 8 neighbours at once: (9, n) candidate land cells
            r = np.clip(_NEIGHBOUR_DR[:, None] + br[None, k], 0, h - 1)
            c = np.clip(_NEIGHBOUR_DC[:, None] + bc[None, k], 0, w - 1)
            lx, ly = self.cell_center(idx[0, r, c], idx[1, r, c])
            bb[k] = np.hypot(lx - bx[None, k], ly - by[None, k]).min(axis=0)
        best[~self.contains_xy(x, y)] = 0.0
        return best

    def with_land(self, land: np.ndarray) -> GridMap:
        """A copy with another mask of the same shape (e.g. extra obstacles)."""
        return GridMap(land, self.resolution_m, self.georef, self.name, self.attribution)
