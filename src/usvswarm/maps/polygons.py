"""Polygon flattening shared by the coastline extract, the land cache and vector maps."""

from __future__ import annotations

import numpy as np

from usvswarm.errors import MapError


def polygon_parts(geoms):
    """Flatten geometries (single, iterable, multi-, collections) to an array of Polygons."""
    import shapely

    if geoms is None:
        return np.empty(0, dtype=object)
    if isinstance(geoms, shapely.Geometry):
        arr = np.array([geoms], dtype=object)
    else:
        arr = np.asarray(list(geoms) if not isinstance(geoms, np.ndarray) else geoms, dtype=object)
        arr = arr.ravel()
    if arr.size == 0:
        return np.empty(0, dtype=object)
    bad = [g for g in arr if not isinstance(g, shapely.Geometry)]
    if bad:
        raise MapError(f"polygons must be shapely geometries, got {type(bad[0]).__name__}")
    for _ in range(3):  # collections of multi-polygons of ... (bounded nesting)
        arr = shapely.get_parts(arr)
    arr = arr[(shapely.get_type_id(arr) == 3) & ~shapely.is_empty(arr)]
    invalid = ~shapely.is_valid(arr)
    if invalid.any():
        fixed = shapely.get_parts(shapely.get_parts(shapely.make_valid(arr[invalid])))
        fixed = fixed[shapely.get_type_id(fixed) == 3]
        arr = np.concatenate([arr[~invalid], fixed])
    return arr
