"""Scripted ship motion: waypoint shuttles and constant course/speed ships (vectorised).

Every ship answers ``states(t) -> (T, 4)``: x_m, y_m, course_rad (map frame: east = 0,
counter-clockwise), speed_mps; NaN rows where the ship is not there (AIS ships before their
first or after their last report). :class:`Traffic` stacks them: ``states(t) -> (T, S, 4)``.

Shuttle rule (``repeat_s``): the ship leaves its first waypoint at ``depart_s + k repeat_s``
(k = 0, 1, ...), runs along the waypoints to the last one, turns straight back along the
same waypoints and waits at the first one for the next departure. Without ``repeat_s`` it
runs once and stays moored at the last waypoint. Before ``depart_s`` it lies at its first
point at rest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from usvswarm.errors import ScenarioError

COL_X, COL_Y, COL_COURSE, COL_SPEED = 0, 1, 2, 3


def nautical_to_math_rad(course_deg: float) -> float:
    """Course clockwise from north (deg) -> map angle east = 0 counter-clockwise (rad)."""
    return math.radians(90.0 - course_deg)


@dataclass(frozen=True)
class ScriptedShip:
    """A ship on a polyline (``points`` (K, 2) m) or on a constant course (``course_rad``)."""

    name: str
    length_m: float
    beam_m: float
    speed_mps: float
    points: np.ndarray
    depart_s: float = 0.0
    repeat_s: float | None = None
    course_rad: float | None = None
    _cum: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        pts = np.asarray(self.points, float).reshape(-1, 2)
        seg = np.hypot(*np.diff(pts, axis=0).T) if len(pts) > 1 else np.zeros(0)
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "_cum", np.concatenate([[0.0], np.cumsum(seg)]))
        if self.repeat_s is not None and self.speed_mps > 0:
            trip = 2.0 * self.route_length_m / self.speed_mps
            if trip > self.repeat_s + 1e-9:
                raise ScenarioError(
                    f"ship {self.name!r}: repeat_s = {self.repeat_s:g} s is shorter than the "
                    f"round trip ({trip:.0f} s at {self.speed_mps:g} m/s over "
                    f"{self.route_length_m:.0f} m)")

    @property
    def route_length_m(self) -> float:
        return float(self._cum[-1])

    def _along(self, d):
        """Position (T, 2) and forward segment direction (T,) at distance d along the route."""
        pts, cum = self.points, self._cum
        if len(pts) == 1 or cum[-1] <= 0:
            first = math.atan2(*(pts[-1] - pts[0])[::-1]) if len(pts) > 1 else 0.0
            return np.broadcast_to(pts[0], (d.size, 2)).copy(), np.full(d.size, first)
        d = np.clip(d, 0.0, cum[-1])
        x = np.interp(d, cum, pts[:, 0])
        y = np.interp(d, cum, pts[:, 1])
        seg = np.clip(np.searchsorted(cum, d, side="right") - 1, 0, len(pts) - 2)
        dxy = pts[seg + 1] - pts[seg]
        return np.column_stack([x, y]), np.arctan2(dxy[:, 1], dxy[:, 0])

    def states(self, t) -> np.ndarray:
        """(T, 4) x_m, y_m, course_rad, speed_mps at times ``t`` (s)."""
        t = np.atleast_1d(np.asarray(t, float))
        out = np.empty((t.size, 4))
        tau = t - self.depart_s
        moving = tau >= 0
        v = self.speed_mps
        if self.course_rad is not None:
            c, s = math.cos(self.course_rad), math.sin(self.course_rad)
            run = np.maximum(tau, 0.0) * v
            out[:, 0] = self.points[0, 0] + run * c
            out[:, 1] = self.points[0, 1] + run * s
            out[:, 2] = self.course_rad
            out[:, 3] = np.where(moving, v, 0.0)
            return out
        length = self.route_length_m
        one_way = length / v if v > 0 else np.inf
        if self.repeat_s is not None and v > 0:
            ph = np.mod(np.maximum(tau, 0.0), self.repeat_s)
            fwd = moving & (ph < one_way)
            back = moving & ~fwd & (ph < 2.0 * one_way)
            d = np.where(fwd, v * ph, np.where(back, length - v * (ph - one_way), 0.0))
            xy, course = self._along(d)
            course = np.where(back, course + math.pi, course)
            speed = np.where(fwd | back, v, 0.0)
        else:
            d = np.where(moving, v * np.maximum(tau, 0.0), 0.0) if v > 0 else np.zeros(t.size)
            xy, course = self._along(d)
            speed = np.where(moving & (d < length), v, 0.0) if v > 0 else np.zeros(t.size)
        out[:, 0:2] = xy
        out[:, 2] = np.arctan2(np.sin(course), np.cos(course))
        out[:, 3] = speed
        return out


@dataclass
class Traffic:
    """All ships of a run: ``states(t) -> (T, S, 4)`` (x_m, y_m, course_rad, speed_mps)."""

    ships: list

    @property
    def names(self) -> list[str]:
        return [s.name for s in self.ships]

    @property
    def lengths_m(self) -> np.ndarray:
        return np.array([s.length_m for s in self.ships], float)

    @property
    def beams_m(self) -> np.ndarray:
        return np.array([s.beam_m for s in self.ships], float)

    def __len__(self) -> int:
        return len(self.ships)

    def states(self, t) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, float))
        if not self.ships:
            return np.zeros((t.size, 0, 4))
        return np.stack([s.states(t) for s in self.ships], axis=1)


def _to_xy(grid, kind: str, value, where: str, key: str) -> np.ndarray:
    pts = np.asarray(value, float).reshape(-1, 2)
    if kind == "m":
        xy = pts
    elif kind == "px":
        xy = np.column_stack(grid.px_to_xy(pts[:, 0], pts[:, 1]))
    else:
        if grid.georef is None:
            raise ScenarioError(f"{where}: {key}: the map has no georeference (use {key[:-7]}_m)")
        xy = np.column_stack(grid.lonlat_to_xy(pts[:, 0], pts[:, 1]))
    inside = np.asarray(grid.contains_xy(xy[:, 0], xy[:, 1]), bool).reshape(-1)
    if not inside.all():
        k = int(np.argmin(inside))
        x0, x1, y0, y1 = grid.extent_m
        raise ScenarioError(
            f"{where}: {key} {np.asarray(value, float).reshape(-1, 2)[k].tolist()} is off the map "
            f"(x {xy[k, 0]:.0f} m, y {xy[k, 1]:.0f} m; the map spans x {x0:.0f}..{x1:.0f} m, "
            f"y {y0:.0f}..{y1:.0f} m)")
    return xy


def resolve_ship(spec, grid, where: str) -> ScriptedShip:
    """A :class:`usvswarm.params.traffic.ShipSpec` in map metres (checks it is on the map)."""
    parts = []
    for what in ("start", "waypoints"):
        for kind in ("m", "px", "lonlat"):
            v = getattr(spec, f"{what}_{kind}")
            if v is not None:
                parts.append(_to_xy(grid, kind, v, where, f"{what}_{kind}"))
    pts = np.vstack(parts)
    course = None if spec.waypoints is not None else (
        nautical_to_math_rad(spec.course_deg) if spec.course_deg is not None else 0.0)
    return ScriptedShip(spec.name, spec.length_m, spec.beam_m, spec.speed_mps, pts,
                        spec.depart_s, spec.repeat_s, course)


def build_traffic(section, grid, base_dir: str = ".") -> Traffic:
    """The scenario's ``[traffic]`` as a :class:`Traffic` (scripted ships, then AIS ships)."""
    ships = []
    for i, spec in enumerate(section.ships):
        ships.append(resolve_ship(spec, grid, f"traffic.ships[{i}] ({spec.name!r})"))
    if section.ais is not None:
        from pathlib import Path

        from usvswarm.traffic.ais import load_ais_traffic

        p = Path(section.ais)
        if not p.is_absolute():
            p = Path(base_dir) / p
        ships.extend(load_ais_traffic(p, grid))
    return Traffic(ships)
