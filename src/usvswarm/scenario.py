"""Scenarios: every input of a run as plain frozen dataclasses, loaded from / dumped to TOML.

A scenario builds nothing: :mod:`usvswarm.pipeline` turns it into a map, a plan, a path and a
simulation. Unknown keys and wrong types are rejected with the key's path
(:class:`~usvswarm.errors.ScenarioError`). Built-in scenarios live in ``usvswarm/data``.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import operator
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from usvswarm.config import from_dict, to_dict
from usvswarm.errors import ScenarioError
from usvswarm.params.guidance import SwarmParams, VirtualTargetParams
from usvswarm.params.planning import SAFETY_M_DEFAULT
from usvswarm.params.reference import ReferenceParams
from usvswarm.params.sensing import SafetyLaw, SensingParams
from usvswarm.params.sim import (
    MAX_EXTENT_M,
    MAX_STEPS,
    MAX_VEHICLES,
    MIN_DT_S,
    Formation,
    SimConfig,
    grid_side,
)
from usvswarm.params.traffic import TrafficSection
from usvswarm.params.vehicles import KinematicParams, OtterParams, VehicleModel

BUILTIN_SCENARIOS = ("portsmouth", "paper-eq1", "narrow-passage", "open-water-1000",
                     "portsmouth-ferry", "portsmouth-inbound")
#: Largest open-water map, cells (``size_px`` rows x columns): 10^9 cells need ~32 GB to plan
#: on (``usvswarm.pipeline.MAP_BYTES_PER_CELL``); the run also checks the memory it has.
MAX_MAP_CELLS = 10**9


class PathKind(enum.Enum):
    """How waypoints become the reference path."""

    SPLINE = "spline"  #: arc-length C2 spline (any waypoint sequence)
    POLYNOMIAL = "polynomial"  #: the paper's cubic y(x) fit, Eq. (1)


#: the one vehicle-model enum (:class:`usvswarm.params.vehicles.VehicleModel`) under the name
#: this module used to give it; TOML ``vehicle.model = "otter" | "kinematic"``
VehicleKind = VehicleModel

__all__ = [
    "BUILTIN_SCENARIOS", "PathKind", "VehicleModel", "VehicleKind", "Formation", "MapSection",
    "PlannerSection", "PathSection", "VehicleSection", "CurrentSection", "InitialSection",
    "VehicleLoss", "SimSection", "OutputsSection", "Scenario", "scenario_from_dict",
    "load_scenario", "builtin_scenario_text", "scenario_to_dict", "dump_scenario",
]


#: the finest map cell a scenario may ask for (m): finer than any chart or GNSS fix
MIN_RESOLUTION_M = 0.01


@dataclass(frozen=True)
class MapSection:
    """Where the land mask comes from.

    ``source``: ``"portsmouth"`` (built-in OSM map), ``"open-water"`` (no land, ``size_px``
    cells) or a file (PNG/NPY/GeoTIFF/GeoJSON/shapefile/GeoPackage/S-57), relative paths
    being relative to the scenario file.
    """

    source: str = "portsmouth"
    resolution_m: float | None = None
    size_px: tuple[int, int] = (800, 800)
    bbox: tuple[float, float, float, float] | None = None
    draught_m: float | None = None

    def __post_init__(self):
        if self.resolution_m is not None and not (
                MIN_RESOLUTION_M <= self.resolution_m and self.resolution_m * max(self.size_px)
                <= MAX_EXTENT_M):
            raise ValueError(
                f"resolution_m must be >= {MIN_RESOLUTION_M:g} m and resolution_m x size_px at "
                f"most {MAX_EXTENT_M:.0e} m, got {self.resolution_m!r} (size_px "
                f"{list(self.size_px)})")
        if min(self.size_px) < 1:
            raise ValueError(f"size_px must be positive, got {self.size_px!r}")
        if self.size_px[0] * self.size_px[1] > MAX_MAP_CELLS:
            raise ValueError(f"size_px {list(self.size_px)} is more than {MAX_MAP_CELLS:.0e} cells")


Point = tuple[float, float]


@dataclass(frozen=True)
class PlannerSection:
    """Start and goal (give each one way: map metres, image pixels (col, row) or lon/lat)."""

    start_m: Point | None = None
    goal_m: Point | None = None
    start_px: Point | None = None
    goal_px: Point | None = None
    start_lonlat: Point | None = None
    goal_lonlat: Point | None = None
    safety_m: float = SAFETY_M_DEFAULT  #: m, paper Sect. 2.3.5 (usvswarm.params.planning)
    current_aware: bool = True

    def __post_init__(self):
        for end in ("start", "goal"):
            given = [k for k in ("m", "px", "lonlat") if getattr(self, f"{end}_{k}") is not None]
            if len(given) > 1:
                raise ValueError(f"give {end} only once, got {', '.join(end + '_' + g for g in given)}")
        if self.safety_m < 0:
            raise ValueError(f"safety_m must be >= 0, got {self.safety_m!r}")


@dataclass(frozen=True)
class PathSection:
    """Reference path: planned by A* (default) or from given waypoints."""

    kind: PathKind = PathKind.SPLINE
    waypoints_px: tuple[Point, ...] | None = None
    waypoints_m: tuple[Point, ...] | None = None
    degree: int = 3
    table_ds_m: float = 0.5


@dataclass(frozen=True)
class VehicleSection:
    """Which vehicle model runs (TOML ``"otter"`` or ``"kinematic"``) and its parameters."""

    model: VehicleModel = VehicleModel.OTTER
    kinematic: KinematicParams = field(default_factory=KinematicParams)
    otter: OtterParams = field(default_factory=OtterParams)
    reference: ReferenceParams = field(default_factory=ReferenceParams)


#: the fastest current a scenario may set (m/s)
MAX_CURRENT_MPS = 12.0


@dataclass(frozen=True)
class CurrentSection:
    """Uniform, constant, irrotational sea current (Eq. 2), m/s toward east and north; its
    speed at most ``MAX_CURRENT_MPS``."""

    east_mps: float = 0.0
    north_mps: float = 0.0

    def __post_init__(self):
        for name in ("east_mps", "north_mps"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name} must be finite, got {getattr(self, name)!r}")
        if not self.speed_mps <= MAX_CURRENT_MPS:
            raise ValueError(
                f"the current's speed {self.speed_mps:.3g} m/s is more than {MAX_CURRENT_MPS:g} "
                "m/s, past the fastest tidal currents (Saltstraumen, ~10 m/s)")

    @property
    def vector(self) -> tuple[float, float]:
        return (self.east_mps, self.north_mps)

    @property
    def speed_mps(self) -> float:
        return math.hypot(self.east_mps, self.north_mps)


@dataclass(frozen=True)
class InitialSection:
    """Initial placement of the swarm around the path's start.

    ``offset_m`` = (along, across) the path's initial tangent (across: left positive) of the
    formation centre relative to the path start.
    """

    n_vehicles: int = 3
    formation: Formation = Formation.LINE_ABREAST
    spacing_m: float = 10.0
    offset_m: Point = (0.0, 0.0)
    jitter_m: float = 0.0
    speed_mps: float = 0.0

    def __post_init__(self):
        try:
            operator.index(self.n_vehicles)
        except TypeError:
            raise ValueError(f"n_vehicles must be an integer, got {self.n_vehicles!r}") from None
        if not 1 <= self.n_vehicles <= MAX_VEHICLES:
            raise ValueError(f"n_vehicles must be in 1..{MAX_VEHICLES}, got {self.n_vehicles!r}")
        if self.spacing_m <= 0:
            raise ValueError(f"spacing_m must be > 0, got {self.spacing_m!r}")
        grid = self.formation in (Formation.GRID, Formation.GRID.value)
        side = grid_side(self.n_vehicles) if grid else self.n_vehicles  # the longer side
        extent = self.spacing_m * side + math.hypot(*self.offset_m) + self.jitter_m
        if not extent <= MAX_EXTENT_M:
            count = "the grid's side, ceil(sqrt(n_vehicles))" if grid else "n_vehicles"
            raise ValueError(
                f"the formation spans {extent:.3g} m (spacing_m x {count} + |offset_m| + "
                f"jitter_m), more than the {MAX_EXTENT_M:.0e} m of any local map frame")


@dataclass(frozen=True)
class VehicleLoss:
    """Vehicle ``vehicle`` stops responding at ``t_s`` (it drifts; the swarm goes on)."""

    vehicle: int
    t_s: float


#: the largest seed (int64: the seed travels as one into the compiled kernels)
SEED_MAX = 2**63 - 1


@dataclass(frozen=True)
class SimSection:
    """Integration and noise: ``gps_noise_m`` (std per axis) with correlation time
    ``gps_noise_tau_s`` (0 = white), vehicle ``losses``, the root ``seed`` of every draw."""

    dt_s: float = SimConfig.dt_s  #: s (defaults and their reasons: usvswarm.params.sim)
    t_max_s: float = SimConfig.t_max_s  #: s
    seed: int = 0  #: root seed of every random draw (-)
    record_dt_s: float = SimConfig.record_dt_s  #: s
    gps_noise_m: float = SimConfig.gps_noise_m  #: m, per axis
    gps_noise_tau_s: float = SimConfig.gps_noise_tau_s  #: s, 0 = white
    losses: tuple[VehicleLoss, ...] = ()

    def __post_init__(self):
        if not self.dt_s >= MIN_DT_S:
            raise ValueError(f"dt_s must be >= {MIN_DT_S:g} s, got {self.dt_s!r}")
        if not self.t_max_s > 0:
            raise ValueError(f"t_max_s must be > 0, got {self.t_max_s!r}")
        if self.t_max_s / self.dt_s > MAX_STEPS:
            raise ValueError(f"t_max_s / dt_s = {self.t_max_s:g} / {self.dt_s:g} is more than "
                             f"the {MAX_STEPS:.0e} steps one run may take")
        if self.record_dt_s < self.dt_s:
            raise ValueError(f"record_dt_s must be >= dt_s, got {self.record_dt_s!r}")
        if not 0 <= self.seed <= SEED_MAX:
            raise ValueError(f"seed must be an integer in [0, 2**63 - 1], got {self.seed!r}")
        if self.gps_noise_m < 0:
            raise ValueError(f"gps_noise_m must be >= 0, got {self.gps_noise_m!r}")
        if self.gps_noise_tau_s < 0:
            raise ValueError(f"gps_noise_tau_s must be >= 0, got {self.gps_noise_tau_s!r}")


@dataclass(frozen=True)
class OutputsSection:
    figures: bool = True
    report: bool = True
    export: bool = True
    animate: bool = False
    collision_m: float = 2.0


@dataclass(frozen=True)
class Scenario:
    """One run: map -> plan -> path -> swarm guidance -> vehicles -> outputs."""

    name: str = "scenario"
    description: str = ""
    map: MapSection = field(default_factory=MapSection)
    planner: PlannerSection = field(default_factory=PlannerSection)
    path: PathSection = field(default_factory=PathSection)
    guidance: VirtualTargetParams = field(default_factory=VirtualTargetParams)
    swarm: SwarmParams = field(default_factory=SwarmParams)
    vehicle: VehicleSection = field(default_factory=VehicleSection)
    current: CurrentSection = field(default_factory=CurrentSection)
    sensing: SensingParams = field(default_factory=SensingParams)
    initial: InitialSection = field(default_factory=InitialSection)
    sim: SimSection = field(default_factory=SimSection)
    outputs: OutputsSection = field(default_factory=OutputsSection)
    traffic: TrafficSection = field(default_factory=TrafficSection)
    #: folder relative map paths are read from (internal: set by :func:`load_scenario`,
    #: never a TOML key)
    base_dir: str = field(default=".", compare=False, metadata={"toml": False})

    def __post_init__(self):
        if self.swarm.safety is SafetyLaw.BARRIER:
            self.swarm.barrier.check_step(self.sim.dt_s, "swarm.barrier.gain_1ps", "sim.dt_s")
        self.vehicle.reference.check_step(self.sim.dt_s, "vehicle.reference.omega_radps",
                                          "sim.dt_s")
        if self.vehicle.model is VehicleModel.OTTER:
            self.vehicle.otter.check_step(self.sim.dt_s, "vehicle.otter.max_substep_s",
                                          "sim.dt_s")
        if self.sim.gps_noise_m > 0 and self.sensing.gnss_noise_m > 0:
            raise ScenarioError(
                "give the GNSS error once: [sensing] gnss_noise_m (sim.gps_noise_m is its "
                f"older name), got sim.gps_noise_m = {self.sim.gps_noise_m!r} and "
                f"sensing.gnss_noise_m = {self.sensing.gnss_noise_m!r}")

    @property
    def gnss(self) -> tuple[float, float]:
        """(sigma_m, tau_s) of the absolute position error, from [sensing] or [sim]."""
        if self.sensing.gnss_noise_m > 0:
            return self.sensing.gnss_noise_m, self.sensing.gnss_tau_s
        return self.sim.gps_noise_m, self.sim.gps_noise_tau_s

    def replace(self, **sections) -> Scenario:
        return dataclasses.replace(self, **sections)

    def with_vehicles(self, n: int) -> Scenario:
        if not 1 <= n <= MAX_VEHICLES:
            raise ScenarioError(f"--vehicles must be in 1..{MAX_VEHICLES}, got {n}")
        try:
            initial = dataclasses.replace(self.initial, n_vehicles=int(n))
        except ValueError as exc:
            raise ScenarioError(f"--vehicles {n}: {exc}") from None
        return self.replace(initial=initial)


def scenario_from_dict(data: dict, where: str = "scenario") -> Scenario:
    """Validate a TOML table into a :class:`Scenario` (errors name ``where: key.path``)."""
    data = dict(data)
    data.pop("base_dir", None)  # internal; older run folders may carry it
    return from_dict(Scenario, data, where=f"{where}: ")


def load_scenario(path_or_name: str | Path) -> Scenario:
    """A scenario from a TOML file, or a built-in one by name (see ``BUILTIN_SCENARIOS``)."""
    p = Path(path_or_name)
    if p.suffix.lower() != ".toml" and str(path_or_name) in BUILTIN_SCENARIOS:
        text = builtin_scenario_text(str(path_or_name))
        sc = _parse(text, f"built-in scenario {path_or_name!r}")
        return dataclasses.replace(sc, base_dir=".")
    if not p.exists():
        raise ScenarioError(
            f"{p}: no such scenario file (built-in names: {', '.join(BUILTIN_SCENARIOS)})"
        )
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{p}: cannot read scenario ({exc})") from None
    data = _toml(text, str(p))
    if "name" not in data:
        data["name"] = p.stem  # an unnamed scenario is named after its file
    sc = scenario_from_dict(data, str(p))
    return dataclasses.replace(sc, base_dir=str(p.resolve().parent))


def _toml(text: str, where: str) -> dict:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{where}: not valid TOML ({exc})") from None


def _parse(text: str, where: str) -> Scenario:
    return scenario_from_dict(_toml(text, where), where)


def builtin_scenario_text(name: str) -> str:
    if name not in BUILTIN_SCENARIOS:
        raise ScenarioError(
            f"unknown built-in scenario {name!r} (choose from {', '.join(BUILTIN_SCENARIOS)})"
        )
    return resources.files("usvswarm.data").joinpath(f"scenarios/{name}.toml").read_text("utf-8")


def scenario_to_dict(sc: Scenario) -> dict:
    """The scenario as a TOML-able dict (every default written out)."""
    return to_dict(sc)


def dump_scenario(sc: Scenario) -> str:
    """The fully resolved scenario as TOML text (every default written out)."""
    import tomli_w

    return tomli_w.dumps(scenario_to_dict(sc))
