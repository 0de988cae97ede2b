"""The sweep axes: one registry entry per axis, and applying axis values to a scenario.

Every axis is one :class:`Axis` line in :data:`AXES`: its name in ``[axes]``, the type of
one value, the check each value must pass, and the scenario field it sets
(``"section.field"``) or the function that sets it. :class:`usvswarm.sweep.spec.SweepAxes`
(the ``[axes]`` table) is generated from the registry, so a new axis is one line here::

    Axis("packet_loss", float, UNIT, "sensing.packet_loss"),

Enum-valued fields (``vehicle.model``, ``swarm.safety``) take the enum as the axis
type: the sweep file gives the lower-case member name (as in a scenario file), the run rows
hold that name, and the value is converted by name to the scenario field's own enum.
Boolean axes (``relative``, ``dead_reckoning``, ``reference``) take TOML ``true``/``false``.
The order of :data:`AXES` is the order of the run product (the last axis varies fastest).

``gps_noise_m`` / ``gps_noise_tau_s`` set the older ``sim.gps_noise_*`` fields and
``gnss_noise_m`` / ``gnss_tau_s`` the ``[sensing]`` ones (the same model, see
:attr:`usvswarm.scenario.Scenario.gnss`); a scenario may give the error in one place only.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from usvswarm.errors import ScenarioError
from usvswarm.params.sensing import SafetyLaw
from usvswarm.params.vehicles import VehicleModel


@dataclass(frozen=True)
class Rule:
    """A check of one axis value: ``test(v)`` must hold; ``text`` says what it requires."""

    test: Callable[[object], bool]
    text: str


POSITIVE = Rule(lambda v: v > 0, "> 0")
NONNEG = Rule(lambda v: v >= 0, ">= 0")
AT_LEAST_ONE = Rule(lambda v: v >= 1, ">= 1")


def _current(axes: dict, base) -> dict:
    """``current_speed_mps`` / ``current_direction_deg`` -> the current's (east, north) m/s."""
    current = base.current
    speed = axes.get("current_speed_mps", current.speed_mps)
    if "current_direction_deg" in axes:
        direction = axes["current_direction_deg"]
    elif current.speed_mps > 0:
        direction = math.degrees(math.atan2(current.east_mps, current.north_mps))
    elif speed > 0:
        raise ScenarioError(
            f"axes.current_speed_mps = {speed!r} needs axes.current_direction_deg "
            "(the base scenario's current is zero, so it has no direction)"
        )
    else:
        direction = 0.0
    e, n = current_en(float(speed), float(direction))
    return {"current": {"east_mps": e, "north_mps": n}}


def _losses(axes: dict, base) -> dict:
    """``loss_time_s``: vehicle 0 stops responding then; a negative time means no loss."""
    from usvswarm.scenario import VehicleLoss

    t = float(axes["loss_time_s"])
    return {"sim": {"losses": (VehicleLoss(0, t),) if t >= 0 else ()}}


def _reference(axes: dict, base) -> dict:
    """``reference``: reference shaping (``[vehicle.reference] enabled``) on or off."""
    ref = dataclasses.replace(base.vehicle.reference, enabled=bool(axes["reference"]))
    return {"vehicle": {"reference": ref}}


UNIT = Rule(lambda v: 0 <= v < 1, ">= 0 and < 1")


@dataclass(frozen=True)
class Axis:
    """One sweep axis (see the module docstring).

    ``target``: the ``"section.field"`` of the scenario the value sets; else ``apply(axes,
    base) -> {section: {field: value}}`` sets it (axes sharing one ``apply`` are applied
    together). ``columns``: the run-row columns of a value that is a tuple (default: the name).
    """

    name: str
    type: type
    rule: Rule | None = None
    target: str | None = None
    apply: Callable[[dict, object], dict] | None = None
    columns: tuple[str, ...] = ()
    doc: str = ""


#: The registry: one line per axis, in run-product order.
AXES: tuple[Axis, ...] = (
    Axis("n_vehicles", int, AT_LEAST_ONE, "initial.n_vehicles"),
    Axis("spacing_m", float, POSITIVE, "initial.spacing_m"),
    Axis("offset_m", tuple[float, float], None, "initial.offset_m",
         columns=("offset_along_m", "offset_across_m"),
         doc="formation centre (along, across) the path start, m"),
    Axis("current_speed_mps", float, NONNEG, apply=_current),
    Axis("current_direction_deg", float, None, apply=_current,
         doc="where the current flows to, deg clockwise from north"),
    Axis("visibility_m", float, POSITIVE, "swarm.visibility_m"),
    Axis("alpha", float, NONNEG, "swarm.alpha"),
    Axis("beta", float, NONNEG, "swarm.beta"),
    Axis("eta_m", float, POSITIVE, "swarm.eta_m"),
    Axis("k_sat", float, POSITIVE, "swarm.k_sat"),
    Axis("gps_noise_m", float, NONNEG, "sim.gps_noise_m"),
    Axis("gps_noise_tau_s", float, NONNEG, "sim.gps_noise_tau_s"),
    Axis("loss_time_s", float, None, apply=_losses,
         doc="vehicle 0 stops responding at that time; negative: no loss"),
    Axis("vehicle_model", VehicleModel, None, "vehicle.model"),
    Axis("reference", bool, None, apply=_reference,
         doc="reference shaping ([vehicle.reference] enabled) on or off"),
    Axis("safety", SafetyLaw, None, "swarm.safety",
         doc='the safety law: "paper" (Eqs. 13-18 alone) or "barrier" (with the filter)'),
    # [sensing] (issue 10): absolute error, relative sensor, radio
    Axis("gnss_noise_m", float, NONNEG, "sensing.gnss_noise_m"),
    Axis("gnss_tau_s", float, NONNEG, "sensing.gnss_tau_s"),
    Axis("relative", bool, None, "sensing.relative"),
    Axis("relative_range_noise_m", float, NONNEG, "sensing.relative_range_noise_m"),
    Axis("relative_bearing_noise_deg", float, NONNEG, "sensing.relative_bearing_noise_deg"),
    Axis("relative_rate_hz", float, POSITIVE, "sensing.relative_rate_hz"),
    Axis("relative_range_m", float, POSITIVE, "sensing.relative_range_m"),
    Axis("broadcast_hz", float, NONNEG, "sensing.broadcast_hz",
         doc="0 = ideal link (then latency_s, packet_loss, radio_range_m must be at default)"),
    Axis("latency_s", float, NONNEG, "sensing.latency_s"),
    Axis("packet_loss", float, UNIT, "sensing.packet_loss"),
    Axis("radio_range_m", float, POSITIVE, "sensing.radio_range_m"),
    Axis("dead_reckoning", bool, None, "sensing.dead_reckoning"),
)

AXIS_BY_NAME: dict[str, Axis] = {a.name: a for a in AXES}


def axis_key_columns(axis: str) -> list[str]:
    """Row columns holding an axis' value (``offset_m`` is two columns)."""
    a = AXIS_BY_NAME.get(axis)
    return list(a.columns) if a is not None and a.columns else [axis]


def _plain(v):
    """An axis value as it appears in a row and in the sweep file (enums by lower-case name)."""
    if isinstance(v, enum.Enum):
        return v.name.lower().replace("_", "-")
    return v


def axis_columns(axes: dict) -> dict:
    """Axis values as flat row columns (``offset_m`` -> ``offset_along_m``, ``offset_across_m``;
    enums by their lower-case name)."""
    cols: dict = {}
    for name, v in axes.items():
        a = AXIS_BY_NAME.get(name)
        if a is not None and a.columns:
            cols.update(zip(a.columns, map(float, v)))
        else:
            cols[name] = _plain(v)
    return cols


def current_en(speed_mps: float, direction_deg: float) -> tuple[float, float]:
    """(east, north) m/s of a current flowing *to* ``direction_deg`` (clockwise from north),
    by :func:`usvswarm.environment.currents.direction_to_vector`; the round-off of the
    cardinal directions (sin(pi) = 1.2e-16) is set to exact zeros."""
    from usvswarm.environment.currents import direction_to_vector

    e, n = (float(c) for c in direction_to_vector(speed_mps, direction_deg))
    return (0.0 if abs(e) < 1e-15 else e), (0.0 if abs(n) < 1e-15 else n)


def _coerce(axis: Axis, value, old):
    """One axis value in the type of the scenario field it sets."""
    if isinstance(old, enum.Enum):
        name = value.name if isinstance(value, enum.Enum) else str(value)
        key = name.strip().upper().replace("-", "_")
        try:
            return type(old)[key]
        except KeyError:
            allowed = [m.name.lower().replace("_", "-") for m in type(old)]
            raise ValueError(f"{axis.name} must be one of {allowed}, got {value!r}") from None
    if axis.type is bool:
        if not isinstance(value, (bool, np.bool_)):
            raise ValueError(f"{axis.name} must be true or false, got {value!r}")
        return bool(value)
    if axis.type is float:
        return float(value)
    if axis.type is int:
        return int(value)
    if isinstance(value, (list, tuple)):
        return tuple(float(v) for v in value)
    return value


def section_updates(base, axes: dict) -> dict[str, dict]:
    """{section: {field: value}} of the axis values (the scenario sections they change)."""
    updates: dict[str, dict] = {}
    applied: set = set()
    for name, value in axes.items():
        axis = AXIS_BY_NAME.get(name)
        if axis is None:
            raise ScenarioError(f"sweep axes: {name}: unknown axis (known: {', '.join(AXIS_BY_NAME)})")
        if axis.target is not None:
            section, fld = axis.target.split(".")
            old = getattr(getattr(base, section), fld)
            updates.setdefault(section, {})[fld] = _coerce(axis, value, old)
        elif axis.apply not in applied:
            applied.add(axis.apply)
            for section, kw in axis.apply(axes, base).items():
                updates.setdefault(section, {}).update(kw)
    return updates


def apply_axes(base, axes: dict, seed: int, run=None):
    """The base scenario with the axis values, the seed and the per-run options applied.

    ``run``: the sweep's ``[run]`` section (``t_max_s``, ``figures``). Outputs (figures,
    report, export, animation) are switched off unless ``run.figures``. Invalid combinations
    raise :class:`ScenarioError` naming the axis values.
    """
    R = dataclasses.replace
    try:
        updates = section_updates(base, axes)
        sim = updates.setdefault("sim", {})
        sim["seed"] = int(seed)
        if run is not None and run.t_max_s is not None:
            sim["t_max_s"] = float(run.t_max_s)
        figures = bool(run.figures) if run is not None else False
        updates["outputs"] = {"figures": figures, "report": figures, "export": False,
                              "animate": False}
        return R(base, **{s: R(getattr(base, s), **kw) for s, kw in updates.items()})
    except (ScenarioError, TypeError, ValueError) as exc:
        if isinstance(exc, ScenarioError) and str(exc).startswith("sweep axes"):
            raise
        shown = ", ".join(f"{k} = {_plain(v)!r}" for k, v in axes.items())
        raise ScenarioError(f"sweep axes ({shown}): {exc}") from None


__all__ = [
    "AXES",
    "Axis",
    "Rule",
    "apply_axes",
    "axis_columns",
    "axis_key_columns",
    "current_en",
]
