"""Maps: georeferenced land/water grids and their sources."""

from usvswarm.maps.grid import GeoReference, GridMap

__all__ = ["GeoReference", "GridMap"]
