"""The sweep file: parsing and validation, the base scenario, and the expansion into runs.

``[axes]`` is :class:`SweepAxes`, generated from the axis registry
:data:`usvswarm.sweep.axes.AXES` (one field per axis, a tuple of values or absent).
``[sample]`` + ``[ranges]`` is the random design (:class:`AxisRange`, :func:`sample_points`).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import tomllib
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from usvswarm.config import from_dict
from usvswarm.errors import ScenarioError
from usvswarm.sweep.axes import AXES, AXIS_BY_NAME, apply_axes, axis_columns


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
class SweepSample:
    """``[sample]``: the random design, ``runs`` points drawn over ``[ranges]``."""

    runs: int = 1

    def __post_init__(self):
        if self.runs < 1:
            raise ValueError(f"runs must be >= 1, got {self.runs!r}")


@dataclass(frozen=True)
class AxisRange:
    """One ``[ranges]`` entry: ``lo``..``hi`` (uniform; integers inclusive for an integer
    axis) or ``choices`` (one of them, each equally likely)."""

    name: str
    lo: float | None = None
    hi: float | None = None
    choices: tuple | None = None

    def draw(self, rng: np.random.Generator, n: int) -> list:
        """``n`` values of this axis drawn from ``rng``."""
        if self.choices is not None:
            return [self.choices[int(i)] for i in rng.integers(0, len(self.choices), n)]
        if AXIS_BY_NAME[self.name].type is int:
            return [int(v) for v in rng.integers(int(self.lo), int(self.hi), n, endpoint=True)]
        return [float(v) for v in rng.uniform(self.lo, self.hi, n)]

    @property
    def text(self) -> str:
        if self.choices is not None:
            return "one of " + ", ".join(map(str, axis_columns_value(self.name, self.choices)))
        return f"uniform in [{self.lo:g}, {self.hi:g}]"


def axis_columns_value(name: str, values) -> list:
    """Values of axis ``name`` as they appear in a row (enums by name)."""
    return [axis_columns({name: v})[name] if not AXIS_BY_NAME[name].columns else v
            for v in values]


def compile_ranges(ranges: dict | None, axes=None, where: str = "sweep") -> tuple[AxisRange, ...]:
    """The ``[ranges]`` table as :class:`AxisRange` (registry order), validated: each key an
    axis not also in ``[axes]``; ``[lo, hi]`` (numbers, lo <= hi, both passing the axis'
    check; numeric axes only, integers for an integer axis) or ``{choices = [...]}``
    (values of the axis' type). Errors name ``where: ranges.<axis>``."""
    if not ranges:
        return ()
    out = []
    for name, spec in ranges.items():
        key = f"{where}: ranges.{name}"
        axis = AXIS_BY_NAME.get(name)
        if axis is None:
            raise ScenarioError(f"{key}: unknown axis (known: {', '.join(AXIS_BY_NAME)})")
        if axes is not None and getattr(axes, name) is not None:
            raise ScenarioError(f"{key}: also in [axes] (give an axis in one place)")
        if isinstance(spec, dict):
            if set(spec) != {"choices"}:
                raise ScenarioError(f"{key}: a table must be {{choices = [...]}}, got {spec!r}")
            try:
                vals = getattr(from_dict(SweepAxes, {name: spec["choices"]}, where=""), name)
            except ScenarioError as exc:
                raise ScenarioError(f"{key}.choices: {str(exc).split(': ', 1)[-1]}") from None
            out.append(AxisRange(name, choices=vals))
            continue
        numeric = axis.type in (int, float)
        if not numeric:
            raise ScenarioError(f"{key}: a {axis.type.__name__} axis takes {{choices = [...]}}, "
                                f"got {spec!r}")
        if not (isinstance(spec, (list, tuple)) and len(spec) == 2):
            raise ScenarioError(f"{key}: expected [lo, hi] or {{choices = [...]}}, got {spec!r}")
        try:
            lo, hi = getattr(from_dict(SweepAxes, {name: list(spec)}, where=""), name)
        except ScenarioError as exc:
            raise ScenarioError(f"{key}: {str(exc).split(': ', 1)[-1]}") from None
        if not lo <= hi:
            raise ScenarioError(f"{key}: lo must be <= hi, got {list(spec)!r}")
        out.append(AxisRange(name, lo=lo, hi=hi))
    order = {a.name: i for i, a in enumerate(AXES)}
    return tuple(sorted(out, key=lambda r: order[r.name]))


#: Tag of the random design's streams: SeedSequence([root_seed, SAMPLE_TAG, crc32(axis)]).
SAMPLE_TAG = 0x5EED5A


def sample_points(spec) -> list[dict]:
    """The random design's points: ``[sample] runs`` dicts {axis: value}, each axis drawn from
    its own stream ``default_rng(SeedSequence([root_seed, SAMPLE_TAG, crc32(axis name)]))``
    (adding an axis to ``[ranges]`` does not change the others' draws). ``[{}]`` without
    ``[sample]``."""
    if spec.sample is None:
        return [{}]
    n = spec.sample.runs
    cols = {}
    for r in compile_ranges(spec.ranges, spec.axes):
        ss = np.random.SeedSequence([int(spec.root_seed), SAMPLE_TAG, zlib.crc32(r.name.encode())])
        cols[r.name] = r.draw(np.random.default_rng(ss), n)
    return [{name: v[j] for name, v in cols.items()} for j in range(n)]


#: most runs one sweep plans (every run's scenario is built before the first starts, some
#: kB each; at 0.16 s per run on 2 cores a million runs is ~1 day)
MAX_RUNS = 1_000_000


@dataclass(frozen=True)
class SweepSpec:
    """A parsed sweep file (see :mod:`usvswarm.sweep`)."""

    name: str = "sweep"
    base: str = "portsmouth"
    seeds: int = 1
    root_seed: int = 0
    description: str = ""
    axes: SweepAxes = field(default_factory=SweepAxes)
    sample: SweepSample | None = None
    ranges: dict[str, object] | None = None
    run: SweepRunSection = field(default_factory=SweepRunSection)
    #: internal (set by :func:`parse_sweep`, never a key of the sweep file)
    base_dir: str = field(default=".", compare=False, metadata={"toml": False})
    source_text: str = field(default="", compare=False, repr=False, metadata={"toml": False})

    def __post_init__(self):
        if not self.name.strip():
            raise ValueError("name must not be empty")
        if self.seeds < 1:
            raise ValueError(f"seeds must be >= 1, got {self.seeds!r}")
        if self.root_seed < 0:
            raise ValueError(f"root_seed must be >= 0, got {self.root_seed!r}")
        if self.sample is not None and not self.ranges:
            raise ValueError("[sample] needs a [ranges] table (the axes to draw)")
        if self.sample is None and self.ranges:
            raise ValueError("[ranges] needs [sample] runs = N (how many points to draw)")
        compile_ranges(self.ranges, self.axes, "ranges")
        if self.n_runs > MAX_RUNS:
            raise ValueError(
                f"the sweep has {self.n_runs:.3g} runs ({self.n_points} points x the [axes] "
                f"product x {self.seeds} seeds), more than the {MAX_RUNS:.0e} one sweep may "
                "plan: split it into several sweeps")

    @property
    def n_points(self) -> int:
        """Points of the random design (1 without ``[sample]``)."""
        return self.sample.runs if self.sample is not None else 1

    @property
    def n_runs(self) -> int:
        return self.n_points * math.prod(len(v) for _, v in self.axes.items()) * self.seeds

    @property
    def ranged_axes(self) -> tuple[AxisRange, ...]:
        """The ``[ranges]`` axes (registry order)."""
        return compile_ranges(self.ranges, self.axes)

    @property
    def axis_names(self) -> list[str]:
        """Every axis of the sweep, ``[axes]`` and ``[ranges]``, in registry order."""
        names = {n for n, _ in self.axes.items()} | {r.name for r in self.ranged_axes}
        return [a.name for a in AXES if a.name in names]


#: Fields of :class:`SweepSpec` that are not keys of the sweep file.
INTERNAL_FIELDS = ("base_dir", "source_text")


def sweep_from_dict(data: dict, where: str = "sweep") -> SweepSpec:
    """Validate a TOML table into a :class:`SweepSpec` (errors name ``where: key.path``)."""
    data = dict(data)
    for internal in INTERNAL_FIELDS:
        if internal in data:
            raise ScenarioError(f"{where}: {internal}: unknown key")
    ranges = data.get("ranges")
    if ranges is not None:
        if not isinstance(ranges, dict):
            raise ScenarioError(f"{where}: ranges: expected a table, got {ranges!r}")
        if "sample" not in data:
            raise ScenarioError(f"{where}: ranges: needs [sample] runs = N (how many points "
                                "to draw)")
        axes = from_dict(SweepAxes, data.get("axes", {}), where=f"{where}: ", prefix="axes.")
        compile_ranges(ranges, axes, where)
    elif "sample" in data:
        raise ScenarioError(f"{where}: sample: needs a [ranges] table (the axes to draw)")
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
    """Every run of the sweep in its deterministic order: random-design points (if any),
    then the ``[axes]`` product, then seeds (fastest). Point ``j``'s seed indices are
    ``j * seeds + k``: each point has its own seeds, shared by its ``[axes]`` product."""
    base = load_base_scenario(spec) if base is None else base
    names = [n for n, _ in spec.axes.items()]
    values = [v for _, v in spec.axes.items()]
    width = max(4, len(str(spec.n_runs - 1)))
    order = {a.name: i for i, a in enumerate(AXES)}
    runs = []
    index = 0
    for j, drawn in enumerate(sample_points(spec)):
        seeds = [seed_for(spec.root_seed, j * spec.seeds + k) for k in range(spec.seeds)]
        for point, k in itertools.product(itertools.product(*values), range(spec.seeds)):
            axes = dict(sorted({**drawn, **dict(zip(names, point))}.items(),
                               key=lambda kv: order[kv[0]]))
            sc = apply_axes(base, axes, seeds[k], spec.run)
            runs.append(SweepRun(f"r{index:0{width}d}", index, tuple(axes.items()),
                                 j * spec.seeds + k, seeds[k], sc))
            index += 1
    return runs


__all__ = [
    "AxisRange",
    "SweepAxes",
    "SweepSample",
    "compile_ranges",
    "sample_points",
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
