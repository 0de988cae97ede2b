"""The sweep file: parsing and validation, the base scenario, and the expansion into runs.

``[axes]`` is :class:`SweepAxes`, generated from the axis registry
:data:`usvswarm.sweep.axes.AXES` (one field per axis, a tuple of values or absent).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from usvswarm.config import from_dict
from usvswarm.errors import ScenarioError
from usvswarm.sweep.axes import AXES, apply_axes, axis_columns


def _check_axes(self) -> None:
    """Every given axis is a non-empty list whose values pass the axis' rule."""
    for axis in AXES:
        values = getattr(self, axis.name)
        if values is None:
            continue
        if len(values) == 0:
            raise ValueError(f"{axis.name}: empty list (omit the axis instead)")
        if axis.rule is not None:
            for v in values:
                if not axis.rule.test(v):
                    raise ValueError(f"{axis.name} must be {axis.rule.text}, got {v!r}")


def _axes_items(self) -> list[tuple[str, tuple]]:
    """The given axes as (name, values) in registry order."""
    return [(a.name, getattr(self, a.name)) for a in AXES if getattr(self, a.name) is not None]


SweepAxes = dataclasses.make_dataclass(
    "SweepAxes",
    [(a.name, tuple[a.type, ...] | None, field(default=None)) for a in AXES],
    namespace={"__post_init__": _check_axes, "items": _axes_items},
    frozen=True,
)
SweepAxes.__module__ = __name__  # for pickle (make_dataclass's ``module`` is Python 3.12+)
SweepAxes.__doc__ = (
    "The swept values (``[axes]``): one optional list per axis of "
    ":data:`usvswarm.sweep.axes.AXES` (absent = the base scenario's value).\n\n"
    + "\n".join(f"``{a.name}``: {a.doc}" for a in AXES if a.doc)
)


@dataclass(frozen=True)
class SweepRunSection:
    """Per-run options: ``t_max_s`` overrides ``sim.t_max_s``; ``figures`` writes run folders."""

    t_max_s: float | None = None
    figures: bool = False

    def __post_init__(self):
        if self.t_max_s is not None and not self.t_max_s > 0:
            raise ValueError(f"t_max_s must be > 0, got {self.t_max_s!r}")


@dataclass(frozen=True)
class SweepSpec:
    """A parsed sweep file (see :mod:`usvswarm.sweep`)."""

    name: str = "sweep"
    base: str = "portsmouth"
    seeds: int = 1
    root_seed: int = 0
    description: str = ""
    axes: SweepAxes = field(default_factory=SweepAxes)
    run: SweepRunSection = field(default_factory=SweepRunSection)
    base_dir: str = field(default=".", compare=False)
    source_text: str = field(default="", compare=False, repr=False)

    def __post_init__(self):
        if not self.name.strip():
            raise ValueError("name must not be empty")
        if self.seeds < 1:
            raise ValueError(f"seeds must be >= 1, got {self.seeds!r}")
        if self.root_seed < 0:
            raise ValueError(f"root_seed must be >= 0, got {self.root_seed!r}")

    @property
    def n_runs(self) -> int:
        return math.prod(len(v) for _, v in self.axes.items()) * self.seeds

    @property
    def axis_names(self) -> list[str]:
        return [n for n, _ in self.axes.items()]


#: Fields of :class:`SweepSpec` that are not keys of the sweep file.
INTERNAL_FIELDS = ("base_dir", "source_text")


def sweep_from_dict(data: dict, where: str = "sweep") -> SweepSpec:
    """Validate a TOML table into a :class:`SweepSpec` (errors name ``where: key.path``)."""
    data = dict(data)
    for internal in INTERNAL_FIELDS:
        if internal in data:
            raise ScenarioError(f"{where}: {internal}: unknown key")
    return from_dict(SweepSpec, data, where=f"{where}: ")


def parse_sweep(text: str, where: str = "sweep", base_dir: str = ".") -> SweepSpec:
    """A :class:`SweepSpec` from TOML text; ``base`` paths are relative to ``base_dir``."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{where}: not valid TOML ({exc})") from None
    spec = sweep_from_dict(data, where)
    return dataclasses.replace(spec, base_dir=str(base_dir), source_text=text)


def load_sweep(path: str | Path) -> SweepSpec:
    """A sweep from a TOML file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError(f"{p}: no such sweep file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{p}: cannot read sweep file ({exc})") from None
    return parse_sweep(text, str(p), str(p.resolve().parent))


def example_sweep_text() -> str:
    from importlib import resources

    return resources.files("usvswarm.data").joinpath("sweeps/example.toml").read_text("utf-8")


def load_example_sweep() -> SweepSpec:
    """The built-in example sweep (``usvswarm sweep --example``)."""
    return parse_sweep(example_sweep_text(), "built-in example sweep")


def dump_spec(spec: SweepSpec) -> str:
    """The sweep file text of ``spec`` (its own text when it was parsed from one)."""
    if spec.source_text:
        return spec.source_text
    import tomli_w

    from usvswarm.config import to_dict

    d = to_dict(spec)
    for k in INTERNAL_FIELDS:
        d.pop(k, None)
    return tomli_w.dumps(d)


def load_base_scenario(spec: SweepSpec):
    """The sweep's base scenario: a built-in name or a TOML path relative to the sweep file."""
    from usvswarm.scenario import BUILTIN_SCENARIOS, load_scenario

    b = spec.base
    if b in BUILTIN_SCENARIOS and not b.lower().endswith(".toml"):
        return load_scenario(b)
    p = Path(b)
    if not p.is_absolute():
        p = Path(spec.base_dir) / p
    if not p.exists():
        raise ScenarioError(
            f"sweep: base: {b!r} is neither a built-in scenario "
            f"({', '.join(BUILTIN_SCENARIOS)}) nor a file ({p})"
        )
    return load_scenario(p)


# --------------------------------------------------------------------------------------
# runs
def seed_for(root_seed: int, seed_index: int) -> int:
    """Seed of seed index ``k``: ``SeedSequence([root_seed, k]).generate_state(1)[0]``."""
    return int(np.random.SeedSequence([int(root_seed), int(seed_index)]).generate_state(1)[0])


@dataclass(frozen=True)
class SweepRun:
    """One run of a sweep: its id, axis values, seed and fully resolved scenario."""

    run_id: str
    index: int
    axes: tuple[tuple[str, object], ...]
    seed_index: int
    seed: int
    scenario: object  #: usvswarm.scenario.Scenario

    def axis_columns(self) -> dict:
        return axis_columns(dict(self.axes))


def plan_runs(spec: SweepSpec, base=None) -> list[SweepRun]:
    """Every run of the sweep in its deterministic order (axes product, then seeds)."""
    base = load_base_scenario(spec) if base is None else base
    names = spec.axis_names
    values = [v for _, v in spec.axes.items()]
    width = max(4, len(str(spec.n_runs - 1)))
    seeds = [seed_for(spec.root_seed, k) for k in range(spec.seeds)]
    runs = []
    for index, (point, k) in enumerate(itertools.product(itertools.product(*values),
                                                         range(spec.seeds))):
        axes = dict(zip(names, point))
        sc = apply_axes(base, axes, seeds[k], spec.run)
        runs.append(SweepRun(f"r{index:0{width}d}", index, tuple(axes.items()), k, seeds[k], sc))
    return runs


__all__ = [
    "SweepAxes",
    "SweepRun",
    "SweepRunSection",
    "SweepSpec",
    "example_sweep_text",
    "load_base_scenario",
    "load_example_sweep",
    "load_sweep",
    "parse_sweep",
    "plan_runs",
    "seed_for",
    "sweep_from_dict",
]
