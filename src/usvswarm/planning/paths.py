"""Reference paths for the online guidance: arc-length parametrised curves in map metres.

Every path is a curve ``r(s)`` in the map frame (x east, y north, metres) parametrised by
arc length ``s`` in ``[0, length]`` (values outside are clamped). It offers the
Serret-Frenet quantities the virtual-target guidance needs (paper Eq. 8-10): the tangent
angle ``psi_f(s)`` (rad, east = 0, counter-clockwise, unwrapped so it is continuous along
``s``) and the signed curvature ``c_c(s)`` (1/m, left turn positive).

Two implementations:

* :class:`PolynomialPath` -- the paper's smoothed path, Eq. (1): a cubic ``y(x)`` fitted to
  the Table 1 waypoints, travelled from ``x_start`` to ``x_end``.
* :class:`SplinePath` -- a C2 cubic spline through any waypoint sequence (also paths that
  turn back in ``x`` and loops), re-parametrised by arc length.

:func:`smooth_path` fits a :class:`SplinePath` to pruned A* waypoints and inserts points of
the A* cell path until the smoothed curve keeps the safety distance from land
(:func:`path_clearance_m`). :meth:`ParametricPath.table` gives a :class:`PathTable`, the
uniform-in-``s`` arrays the numba guidance kernel interpolates linearly.

>>> import numpy as np
>>> p = SplinePath.from_waypoints(np.array([[0.0, 0.0], [30.0, 40.0]]))
>>> round(p.length, 9), p.position(25.0).round(9).tolist(), float(p.curvature(10.0))
(50.0, [15.0, 20.0], 0.0)

Modules: :mod:`~usvswarm.planning.path_protocol` (protocol, table, conformance check),
:mod:`~usvswarm.planning.arclength` (shared arc-length machinery),
:mod:`~usvswarm.planning.polynomial_path`, :mod:`~usvswarm.planning.spline_path` and
:mod:`~usvswarm.planning.smoothing` (clearance and safe smoothing); this module re-exports
their public names.
"""

from __future__ import annotations

from usvswarm.planning.path_protocol import ParametricPath, PathTable, check_path
from usvswarm.planning.polynomial_path import PAPER_TABLE1_PX, PolynomialPath
from usvswarm.planning.smoothing import path_clearance_m, smooth_path
from usvswarm.planning.spline_path import SplinePath

__all__ = [
    "PAPER_TABLE1_PX",
    "ParametricPath",
    "PathTable",
    "PolynomialPath",
    "SplinePath",
    "check_path",
    "path_clearance_m",
    "smooth_path",
]
