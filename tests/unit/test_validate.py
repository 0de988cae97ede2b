"""The shared positive-number validator: one rule, one message, the caller's typed error."""

import math
import subprocess
import sys

import pytest

from usvswarm.errors import MapError, PlanningError, UsvSwarmError
from usvswarm.validate import non_negative, positive


@pytest.mark.parametrize("value", [1, 2.5, "3", 1e-300, 1e300])
def test_positive_accepts(value):
    assert positive("x_m", value, error=MapError) == float(value)


@pytest.mark.parametrize("value", [0, -1, "-2", math.nan, math.inf, -math.inf, "abc", None, True,
                                   [1.0], 10**400])
def test_positive_rejects_with_the_typed_error(value):
    with pytest.raises(PlanningError) as err:
        positive("ds_m", value, where="file.toml", unit="metres", error=PlanningError)
    msg = str(err.value)
    assert msg.startswith("file.toml: ds_m must be a ") and msg.endswith(repr(value))
    assert "\n" not in msg and "of metres" in msg


def test_non_negative_and_default_error():
    assert non_negative("draught_m", 0) == 0.0
    with pytest.raises(UsvSwarmError, match="draught_m must be a non-negative number, got -1"):
        non_negative("draught_m", -1)


def test_validate_is_numba_and_numpy_free():
    code = ("import sys, usvswarm.validate; "
            "print(sorted(m for m in ('numpy', 'numba') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_maps_use_it():
    from usvswarm.maps.coastline import grid_for_bbox

    with pytest.raises(MapError, match="resolution_m must be a positive number of metres, got 0"):
        grid_for_bbox(-1.01, 50.0, -1.0, 50.01, 0)
    with pytest.raises(MapError, match="m.npy: resolution_m must be a number of metres"):
        _load_npy_with("x")


def _load_npy_with(res):
    import tempfile
    from pathlib import Path

    import numpy as np

    from usvswarm.maps.io import load_map

    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "m.npy"
        np.save(f, np.zeros((4, 4), bool))
        return load_map(f, res)
