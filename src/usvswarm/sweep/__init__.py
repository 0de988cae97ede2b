"""Monte-Carlo sweeps on Dask: a base scenario x a cartesian product of axes x seeds.

A sweep file (TOML, strictly validated like a scenario)::

    name = "example"
    base = "portsmouth"          # built-in scenario name or a scenario TOML (relative to here)
    seeds = 3                    # seeds per axis point
    root_seed = 42
    [axes]                       # every axis optional; each a list
    n_vehicles = [2, 5, 10]
    current_speed_mps = [0.0, 0.1, 0.2]
    current_direction_deg = [90.0]   # where the current flows TO, deg clockwise from north
    [run]
    t_max_s = 1800.0             # optional override of sim.t_max_s
    figures = false              # true: every run also writes DIR/runs/<run_id>/ with figures

Runs are the cartesian product of the given axes (in the order of the axis registry, the
last axis varying fastest) times the seed indices ``k = 0..seeds-1`` (fastest of
all). ``run_id`` is ``"r%04d"`` of the position in that order, so a sweep file always maps a
run id to the same axis values and seed. The seed of index ``k`` is
``SeedSequence([root_seed, k]).generate_state(1)[0]``, the *same* at every axis point: common
random numbers, so differences between axis points are not masked by different noise draws.

**Random (Monte-Carlo) design.** A product grid over many axes is too large to run; instead
``[sample] runs = N`` draws N points over ``[ranges]``::

    [sample]
    runs = 500
    [ranges]                     # one entry per axis (not also in [axes])
    n_vehicles = [2, 20]         # [lo, hi]: uniform; integers inclusive for an integer axis
    gnss_noise_m = [0.0, 1.0]    #           uniform continuous for a float axis
    current_direction_deg = { choices = [0.0, 90.0, 180.0, 270.0] }  # any axis: one of them
    [axes]
    safety = ["paper", "barrier"]    # crossed with every drawn point

Each ``[ranges]`` axis is drawn from its own stream,
``default_rng(SeedSequence([root_seed, SAMPLE_TAG, crc32(axis name)]))``, so a design is
reproducible and adding an axis leaves the others' draws unchanged. Runs are: drawn points
(slowest), then the ``[axes]`` product, then seeds; point ``j``'s seed indices are
``j * seeds + k``, so every point has its own noise draws while the ``[axes]`` product of a
point shares them (common random numbers: ``safety = ["paper", "barrier"]`` runs each point
with both laws on the same seed). Bad ranges are one-line errors naming ``ranges.<axis>``.

**Both laws side by side.** When ``safety`` is an axis (in ``[axes]`` or ``[ranges]``),
``summary.html`` opens with the outcome per law (success with its Wilson 95 % interval, near
misses, collisions, minimum true separation, time to arrive) and every success table and
figure shows the laws side by side; ``usvswarm sweep`` prints the same table under its
summary line. Axes with many distinct values (a ``[ranges]`` axis) are tabled in bins.

Each run executes in a Dask worker and yields one row (run id, axis values, seed, every scalar
of ``metrics.json``, per-vehicle distance and energy summed, wall time, status, error). Rows
are appended to ``DIR/runs.csv`` as they finish (the journal: a killed sweep loses no finished
run), ``DIR/runs.parquet`` is rewritten atomically every few runs, and ``DIR/summary.html`` +
``DIR/figures/`` are written at the end. ``resume=True`` runs only the run ids missing from the
journal (rows recorded as errors are not re-run). ``DIR/sweep.json`` holds the resolved base
scenario, the run table and a fingerprint: a non-empty DIR of another sweep is refused, one
of the same sweep needs ``--resume``; an ``flock`` keeps two sweeps out of one folder.

A run *succeeds* when it arrived, no pair of vehicles came within the collision distance
(``outputs.collision_m``, 2 m; true positions: ``collisions = 0``) and no vehicle grounded
(``groundings = 0``); a run that raised is
recorded with ``status = "error"`` (type and message) and counts as not successful. Each
distinct plan (A*, waypoints, smooth path) is computed once per sweep, in its own Dask task,
and handed to the runs that share its planning inputs (the seeds and swarm axes of one
map/route/current); the workers load their imports and compiled kernels before the first
run. So each row's ``wall_time_s`` is the run's own whole wall time in the worker and
``sim_wall_time_s`` the simulation's part of it.

The package, in the order a run flows through it:

- :mod:`~usvswarm.sweep.axes`: **the axis registry** ``AXES``. A new axis is one
  ``Axis(name, value type, check, "section.field")`` line there; ``[axes]``, the run
  product, the scenario it sets and its row column follow from it.
- :mod:`~usvswarm.sweep.spec`: the sweep file (parsing, validation), the base scenario,
  seeds and the expansion into runs.
- :mod:`~usvswarm.sweep.worker`: one run in a worker: the plan cache, the pipeline, the row.
- :mod:`~usvswarm.sweep.journal`: ``runs.csv`` / ``runs.parquet``, ``sweep.json``, the
  folder lock, resume; :class:`RunStatus`.
- :mod:`~usvswarm.sweep.runner`: the Dask cluster, submitting and collecting, the CLI.
- :mod:`~usvswarm.sweep.stats` (Wilson and Student-t intervals, tables per axis) and
  :mod:`~usvswarm.sweep.summary` (figures and ``summary.html`` through
  :mod:`usvswarm.viz.sweep_figures`, which draws what it is given).
"""

from usvswarm.sweep.axes import AXES, Axis, apply_axes, axis_columns, current_en
from usvswarm.sweep.journal import (
    LOCK_NAME,
    Journal,
    RunStatus,
    load_runs,
    prepare_sweep_dir,
    read_journal,
    row_status,
    row_success,
    sweep_fingerprint,
    write_parquet,
    write_run_scenarios,
)
from usvswarm.sweep.runner import (
    DEFAULT_SWEEP_OUT,
    PARQUET_EVERY,
    SweepResult,
    default_workers,
    local_cluster,
    run_sweep,
    run_sweep_cli,
)
from usvswarm.sweep.spec import (
    SweepAxes,
    SweepRun,
    SweepRunSection,
    SweepSpec,
    example_sweep_text,
    load_base_scenario,
    load_example_sweep,
    load_sweep,
    parse_sweep,
    plan_runs,
    seed_for,
    sweep_from_dict,
)
from usvswarm.sweep.stats import mean_ci, success_table, wilson_interval, xte_table
from usvswarm.sweep.summary import write_sweep_summary
from usvswarm.sweep.worker import (
    BASE_COLUMNS,
    STATUS_COLUMNS,
    cached_plan,
    execute_run,
    is_success,
    make_row,
    metric_columns,
    run_pipeline,
)

__all__ = [
    "AXES",
    "Axis",
    "BASE_COLUMNS",
    "DEFAULT_SWEEP_OUT",
    "Journal",
    "LOCK_NAME",
    "PARQUET_EVERY",
    "RunStatus",
    "STATUS_COLUMNS",
    "SweepAxes",
    "SweepResult",
    "SweepRun",
    "SweepRunSection",
    "SweepSpec",
    "apply_axes",
    "axis_columns",
    "cached_plan",
    "current_en",
    "default_workers",
    "example_sweep_text",
    "execute_run",
    "is_success",
    "load_base_scenario",
    "load_example_sweep",
    "load_runs",
    "load_sweep",
    "local_cluster",
    "make_row",
    "mean_ci",
    "metric_columns",
    "parse_sweep",
    "plan_runs",
    "prepare_sweep_dir",
    "read_journal",
    "row_status",
    "row_success",
    "run_pipeline",
    "run_sweep",
    "run_sweep_cli",
    "seed_for",
    "success_table",
    "sweep_fingerprint",
    "sweep_from_dict",
    "wilson_interval",
    "write_parquet",
    "write_run_scenarios",
    "write_sweep_summary",
    "xte_table",
]
