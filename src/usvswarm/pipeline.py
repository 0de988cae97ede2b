"""The one place that composes a run: scenario -> map -> plan -> path -> simulate -> outputs.

``usvswarm run``, ``demo``, ``plan`` and ``sweep`` all call these functions.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from usvswarm.errors import MapError, PlanningError, ScenarioError
from usvswarm.maps.grid import GridMap
from usvswarm.params.planning import SAFETY_M_DEFAULT
from usvswarm.params.sensing import SafetyLaw
from usvswarm.params.vehicles import VehicleModel
from usvswarm.scenario import PathKind, Scenario, dump_scenario

DEFAULT_OUT = "usvswarm-out"
#: memory per map cell of a run, bytes: land mask and traversable mask (1 + 1), distance
#: transform, A* cost and parent arrays (8 each), closed set and slack (project estimate)
MAP_BYTES_PER_CELL = 32


# --------------------------------------------------------------------------------------
# map
def resolve_map(section, base_dir: str = ".") -> GridMap:
    """The scenario's [map] section as a GridMap (built-in, open water or a file)."""
    src = section.source
    if src == "portsmouth":
        from usvswarm.maps.coastline import portsmouth

        return portsmouth()
    if src == "open-water":
        from usvswarm.memory import check_fits

        res = section.resolution_m or 3.6
        h, w = section.size_px
        check_fits(h * w * MAP_BYTES_PER_CELL, f"map.size_px = [{h}, {w}] ({h * w:.3g} cells)",
                   ScenarioError, "use fewer, larger cells (map.resolution_m)")
        return GridMap(np.zeros((h, w), bool), res, name="open-water")
    from usvswarm.maps.io import load_map

    p = Path(src)
    if not p.is_absolute():
        p = Path(base_dir) / p
    return load_map(p, section.resolution_m, bbox=section.bbox, draught_m=section.draught_m)


def resolve_point(grid: GridMap, what: str, m=None, px=None, lonlat=None):
    """(x, y) map metres from one of: metres, image pixels (col, row), lon/lat degrees."""
    if m is not None:
        return float(m[0]), float(m[1])
    if px is not None:
        x, y = grid.px_to_xy(px[0], px[1])
        return float(x), float(y)
    if lonlat is not None:
        lon, lat = float(lonlat[0]), float(lonlat[1])
        if not (-180.0 <= lon <= 180.0 and -90.0 <= lat <= 90.0):
            raise ScenarioError(f"planner.{what}_lonlat: ({lon!r}, {lat!r}) is not a longitude "
                                "in -180..180 and a latitude in -90..90 degrees")
        x, y = grid.lonlat_to_xy(lon, lat)
        return float(x), float(y)
    raise ScenarioError(f"planner.{what}: give {what}_m, {what}_px or {what}_lonlat")


# --------------------------------------------------------------------------------------
# plan
@dataclass
class Plan:
    """The offline layer's product: route, waypoints and the smooth reference path."""

    grid: GridMap
    safety_m: float
    start_xy: tuple[float, float]
    goal_xy: tuple[float, float]
    waypoints_xy: np.ndarray
    path: object
    path_min_clearance_m: float
    route: object | None = None
    traversable: np.ndarray | None = None
    wall_time_s: float = 0.0

    def plot(self, ax=None):
        """The map, safety zone, cell path, waypoints and smooth path (plan.png)."""
        from usvswarm.viz.figures import plot_plan

        cells_xy = (self.grid.cells_to_xy(self.route.cells) if self.route is not None
                    else np.zeros((0, 2)))
        trav = self.traversable
        if trav is None:
            from usvswarm.planning.cost import traversable_mask

            trav = traversable_mask(self.grid, self.safety_m)
        return plot_plan(self.grid, trav, cells_xy, self.waypoints_xy, self.path,
                         self.safety_m, self.start_xy, self.goal_xy)

    def to_json(self) -> dict:
        g = self.grid
        wp = np.asarray(self.waypoints_xy, float)
        px = np.column_stack([wp[:, 0] / g.resolution_m - 0.5, g.height - wp[:, 1] / g.resolution_m - 0.5])
        route = self.route
        d = {
            "cells": route.cells.tolist() if route is not None else [],
            "cost": float(route.cost) if route is not None else None,
            "cost_unit": route.cost_unit if route is not None else None,
            "expanded": int(route.expanded) if route is not None else 0,
            "start_m": list(self.start_xy),
            "goal_m": list(self.goal_xy),
            "waypoints_m": wp.tolist(),
            "waypoints_px": px.tolist(),
            "safety_m": float(self.safety_m),
            "resolution_m": g.resolution_m,
            "path_length_m": float(self.path.length),
            "path_min_clearance_m": _finite_or_none(self.path_min_clearance_m),
            "path_kind": type(self.path).__name__,
            "plan_wall_time_s": float(self.wall_time_s),
            "map": {
                "name": g.name,
                "resolution_m": g.resolution_m,
                "shape": list(g.shape),
                "attribution": g.attribution,
                "georef": dataclasses.asdict(g.georef) if g.georef is not None else None,
            },
        }
        if g.georef is not None:
            lon, lat = g.xy_to_lonlat(wp[:, 0], wp[:, 1])
            d["waypoints_lonlat"] = np.column_stack([lon, lat]).tolist()
        return d


def _finite_or_none(v):
    v = float(v)
    return v if np.isfinite(v) else None


def make_path(waypoints_xy, kind: PathKind, grid: GridMap, safety_m: float, cells_xy=None, degree=3):
    """Waypoints -> reference path (the paper's polynomial or the arc-length spline)."""
    from usvswarm.planning import paths

    wp = np.asarray(waypoints_xy, float)
    if kind is PathKind.POLYNOMIAL:
        try:
            path = paths.PolynomialPath.fit(wp, degree=degree)
        except ValueError as exc:
            raise PlanningError(f"path.kind = polynomial: {exc}") from None
    elif cells_xy is not None and grid.land.any():
        path = paths.smooth_path(wp, grid, safety_m, cells_xy=cells_xy)
    else:
        path = paths.SplinePath.from_waypoints(wp)
    _check_path_on_water(path, grid)
    return path


#: samples of the path per pass of :func:`_check_path_on_water` (bounded memory)
PATH_CHECK_CHUNK = 1_000_000


def _check_path_on_water(path, grid: GridMap) -> None:
    """A reference path that crosses land or leaves the map is a user error, not a run.
    Sampled every half cell, a chunk of samples at a time (a long path on a fine map)."""
    n = max(2, int(np.ceil(path.length / (0.5 * grid.resolution_m))) + 1)
    step = path.length / (n - 1)
    for i0 in range(0, n, PATH_CHECK_CHUNK):
        s = np.minimum(np.arange(i0, min(n, i0 + PATH_CHECK_CHUNK)) * step, path.length)
        xy = np.asarray(path.position(s), float)
        bad = grid.is_land_xy(xy[:, 0], xy[:, 1])
        if np.any(bad):
            k = int(np.argmax(bad))
            where = ("leaves the map" if not grid.contains_xy(xy[k, 0], xy[k, 1])
                     else "crosses land")
            raise PlanningError(
                f"the reference path {where} at x {xy[k, 0]:.1f} m, y {xy[k, 1]:.1f} m "
                f"(s = {s[k]:.1f} m of {path.length:.1f} m); move the waypoints or raise the "
                "safety distance")


def make_plan(
    grid: GridMap,
    start_xy,
    goal_xy,
    *,
    safety_m: float = SAFETY_M_DEFAULT,
    current_en=None,
    speed_mps: float | None = None,
    kind: PathKind = PathKind.SPLINE,
    degree: int = 3,
) -> Plan:
    """Constrained A* from start to goal, line-of-sight waypoints, smooth path (offline layer)."""
    from usvswarm.planning import paths
    from usvswarm.planning.astar import plan_route
    from usvswarm.planning.cost import traversable_mask
    from usvswarm.planning.waypoints import prune_waypoints

    t0 = time.perf_counter()
    use_current = current_en is not None and np.hypot(*current_en) > 0
    route = plan_route(
        grid,
        start_xy,
        goal_xy,
        safety_m=safety_m,
        current_en=tuple(current_en) if use_current else None,
        speed_mps=speed_mps if use_current else None,
    )
    if len(route.cells) < 2:
        raise PlanningError(
            f"start (x {start_xy[0]:.1f} m, y {start_xy[1]:.1f} m) and goal (x {goal_xy[0]:.1f} m, "
            f"y {goal_xy[1]:.1f} m) are in the same cell: nothing to plan"
        )
    trav = traversable_mask(grid, safety_m)
    wp_cells = prune_waypoints(route.cells, trav)
    wp = grid.cells_to_xy(wp_cells)
    # the exact start and goal replace their cell centres
    wp[0] = start_xy
    wp[-1] = goal_xy
    cells_xy = grid.cells_to_xy(route.cells)
    path = make_path(wp, kind, grid, safety_m, cells_xy=cells_xy, degree=degree)
    if isinstance(path, paths.SplinePath) and hasattr(path, "waypoints"):
        wp = np.asarray(path.waypoints, float)
    clearance = paths.path_clearance_m(path, grid)
    return Plan(grid, safety_m, tuple(start_xy), tuple(goal_xy), wp, path, clearance, route, trav,
                time.perf_counter() - t0)


def plan_scenario(sc: Scenario, grid: GridMap | None = None) -> Plan:
    """The offline layer of a scenario (A* unless the scenario gives waypoints)."""
    from usvswarm.planning import paths

    grid = grid if grid is not None else resolve_map(sc.map, sc.base_dir)
    ps = sc.path
    if ps.waypoints_px is not None or ps.waypoints_m is not None:
        if ps.waypoints_px is not None:
            wp = np.array([grid.px_to_xy(c, r) for c, r in ps.waypoints_px], float)
        else:
            wp = np.asarray(ps.waypoints_m, float)
        if len(wp) < 2:
            raise ScenarioError("path.waypoints: need at least two waypoints")
        t0 = time.perf_counter()
        path = make_path(wp, ps.kind, grid, sc.planner.safety_m, degree=ps.degree)
        clearance = paths.path_clearance_m(path, grid)
        return Plan(grid, sc.planner.safety_m, tuple(wp[0]), tuple(wp[-1]), wp, path, clearance,
                    wall_time_s=time.perf_counter() - t0)
    pl = sc.planner
    start = resolve_point(grid, "start", pl.start_m, pl.start_px, pl.start_lonlat)
    goal = resolve_point(grid, "goal", pl.goal_m, pl.goal_px, pl.goal_lonlat)
    cur = sc.current.vector if pl.current_aware and sc.current.speed_mps > 0 else None
    return make_plan(grid, start, goal, safety_m=pl.safety_m, current_en=cur,
                     speed_mps=sc.guidance.speed_mps, kind=ps.kind, degree=ps.degree)


# --------------------------------------------------------------------------------------
# simulate
def simulate_scenario(sc: Scenario, plan: Plan, progress=None):
    """The online layer of a scenario on a plan: a :class:`SimResult`."""
    from usvswarm.sim.engine import SimConfig, initial_formation, simulate

    rng = np.random.default_rng(sc.sim.seed)
    pos, heading = initial_formation(
        plan.path,
        sc.initial.n_vehicles,
        sc.initial.formation,
        spacing_m=sc.initial.spacing_m,
        offset_m=sc.initial.offset_m,
        jitter_m=sc.initial.jitter_m,
        rng=rng,
    )
    vk = sc.vehicle.model
    cfg = SimConfig(
        dt_s=sc.sim.dt_s,
        t_max_s=sc.sim.t_max_s,
        record_dt_s=sc.sim.record_dt_s,
        gps_noise_m=sc.gnss[0],
        gps_noise_tau_s=sc.gnss[1],
        losses=tuple((lo.vehicle, lo.t_s) for lo in sc.sim.losses),
    )
    vparams = sc.vehicle.otter if vk is VehicleModel.OTTER else sc.vehicle.kinematic
    traffic = None
    if sc.traffic.has_traffic:  # ships (usvswarm.traffic)
        from usvswarm.traffic.ships import build_traffic

        traffic = build_traffic(sc.traffic, plan.grid, sc.base_dir)
    return simulate(
        plan.path,
        plan.grid,
        pos,
        heading,
        vehicle=vk,
        vehicle_params=vparams,
        vt=sc.guidance,
        swarm=sc.swarm,
        current_en=sc.current.vector,
        config=cfg,
        rng=rng,
        initial_speed_mps=sc.initial.speed_mps,
        progress=progress,
        sensing=dataclasses.replace(sc.sensing, gnss_noise_m=sc.gnss[0], gnss_tau_s=sc.gnss[1]),
        barrier=sc.swarm.barrier if sc.swarm.safety is SafetyLaw.BARRIER else None,
        reference=sc.vehicle.reference if sc.vehicle.reference.enabled else None,
        seed=sc.sim.seed,
        traffic=traffic,
        traffic_params=sc.traffic,
    )


@dataclass
class RunOutcome:
    out_dir: Path
    plan: Plan
    result: object
    metrics: dict
    files: dict


def prepare_out_dir(out_dir: str | Path, overwrite: bool = False) -> Path:
    """Create the output folder; refuse to overwrite a non-empty one unless asked."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ScenarioError(f"--out {out}: exists and is not a folder")
    if out.exists() and any(out.iterdir()) and not overwrite:
        raise ScenarioError(
            f"--out {out}: folder exists and is not empty (use --overwrite or another --out)"
        )
    out.mkdir(parents=True, exist_ok=True)
    return out


def write_plan_outputs(plan: Plan, out: Path, figure: bool = True) -> dict:
    from usvswarm.fileio import write_json

    files = {"plan.json": write_json(out / "plan.json", plan.to_json())}
    if figure:
        from usvswarm.viz.figures import save_figure

        files["plan.png"] = save_figure(plan.plot(), out / "plan.png")
    return files


def write_path_csv(path, out: Path, ds_m: float = 1.0) -> Path:
    from usvswarm.fileio import write_text

    tab = path.table(ds_m)
    lines = ["s_m,x_m,y_m,psi_rad,kappa_1pm"]
    lines += [f"{s:.4f},{x:.4f},{y:.4f},{p:.6f},{k:.8f}" for s, x, y, p, k in
              zip(tab.s, tab.x, tab.y, tab.psi, tab.kappa)]
    return write_text(out / "path.csv", "\n".join(lines) + "\n")


def run_scenario(sc: Scenario, out_dir: str | Path = DEFAULT_OUT, *, overwrite: bool = False,
                 progress=None, animate: bool | None = None, write: bool = True,
                 plan: Plan | None = None) -> RunOutcome:
    """Plan (unless ``plan`` is given), simulate, measure and write the run folder.

    ``write=False`` returns the outcome without touching the disk (sweeps).
    """
    from usvswarm.fileio import write_json, write_npy, write_text
    from usvswarm.metrics import compute_metrics

    out = prepare_out_dir(out_dir, overwrite) if write else Path(out_dir)
    t0 = time.perf_counter()
    plan = plan if plan is not None else plan_scenario(sc)
    t1 = time.perf_counter()
    result = simulate_scenario(sc, plan, progress=progress)
    t2 = time.perf_counter()
    metrics = compute_metrics(result, plan.grid, plan.path, eta_m=sc.swarm.eta_m,
                              collision_m=sc.outputs.collision_m)
    metrics["path_min_clearance_m"] = _finite_or_none(plan.path_min_clearance_m)
    metrics["plan_wall_time_s"] = t1 - t0
    metrics["sim_wall_time_s"] = t2 - t1
    metrics["seed"] = sc.sim.seed
    files: dict = {}
    if not write:
        return RunOutcome(out, plan, result, metrics, files)
    files["scenario.toml"] = write_text(out / "scenario.toml", dump_scenario(sc))
    files.update(write_plan_outputs(plan, out, figure=False))
    files["map.npy"] = write_npy(out / "map.npy", plan.grid.land)
    files["path.csv"] = write_path_csv(plan.path, out)
    files["trajectories.csv"] = out / "trajectories.csv"  # written by usvswarm.outputs.write_outputs
    files["metrics.json"] = write_json(out / "metrics.json", metrics)
    if "traffic" in result.extras:  # ships.csv (usvswarm.traffic), read by replay and exports
        from usvswarm.fileio import atomic_write

        ships = result.extras["traffic"].to_frame(result.t)
        files["ships.csv"] = atomic_write(
            out / "ships.csv", lambda p: ships.to_csv(p, index=False, float_format="%.6f"))
    from usvswarm.outputs import write_outputs

    files.update(write_outputs(sc, plan, result, metrics, out,
                               animate if animate is not None else sc.outputs.animate))
    return RunOutcome(out, plan, result, metrics, files)


__all__ = [
    "Plan",
    "RunOutcome",
    "make_plan",
    "make_path",
    "plan_scenario",
    "resolve_map",
    "resolve_point",
    "run_scenario",
    "simulate_scenario",
    "MapError",
]
