"""Fill numba's cache before the test workers start (``python tests/warm_kernels.py PART``).

The suite runs on pytest-xdist workers (``-n auto``, see ``pyproject.toml``). Every worker
would otherwise compile the same big kernels at the same moment (each compile is
single-threaded, and most test files need the simulation engine), so the controller first
runs the parts below side by side, one process each (``tests/conftest.py``); the workers
then load the kernels from the cache. A part that fails only costs the workers a compile.
"""

from __future__ import annotations

import dataclasses
import sys
import tempfile
from pathlib import Path

import numpy as np


def _engine_threaded():
    """The threaded stages (a run of 300 vehicles on two threads), the Python fronts of the
    guidance and the swarm sums, and the Otter kernel called from Python."""
    import numba

    from usvswarm.guidance import NeighbourMethod, guidance, interaction_sum
    from usvswarm.planning.paths import SplinePath
    from usvswarm.sim.engine import SimConfig, initial_formation, simulate
    from usvswarm.vehicles import VehicleModel, initial_state, params_array
    from usvswarm.vehicles.base import vehicle_step

    path = SplinePath.from_waypoints(np.array([[0.0, 0.0], [400.0, 100.0], [800.0, 0.0]]))
    pos, psi = initial_formation(path, 300, "grid", spacing_m=8.0)
    if numba.config.NUMBA_NUM_THREADS >= 2:
        simulate(path, None, pos, psi, vehicle="otter", config=SimConfig(t_max_s=1.0, threads=2))
    p = np.random.default_rng(0).uniform(0.0, 100.0, (40, 2))
    for method in (NeighbourMethod.ALL_PAIRS, NeighbourMethod.CELL_LIST):
        interaction_sum(p, method=method)
    guidance(p, np.zeros_like(p), np.zeros(len(p)), 0.0, path.table(0.5))
    for model in VehicleModel:
        st = initial_state(model, p[:3], np.zeros(3), np.zeros(3))
        vehicle_step(int(model), st, np.ones(3), np.zeros(3), np.zeros(2), 0.1,
                     params_array(model), np.ones(3, np.bool_))


def _pipeline_serial():
    """A short Portsmouth run through the whole pipeline: planning, the serial engine,
    metrics, figures, replay, report and exports."""
    from usvswarm.pipeline import run_scenario
    from usvswarm.scenario import load_scenario

    sc = load_scenario("portsmouth")
    sc = sc.replace(sim=dataclasses.replace(sc.sim, t_max_s=20.0))
    with tempfile.TemporaryDirectory() as tmp:
        run_scenario(sc, Path(tmp) / "run")


PARTS = {"engine-threaded": _engine_threaded, "pipeline-serial": _pipeline_serial}

if __name__ == "__main__":
    PARTS[sys.argv[1]]()
