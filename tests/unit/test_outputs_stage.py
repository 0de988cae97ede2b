"""The output stage of a run folder gives the same files in one process or with a forked
helper (exports and half of the figures), and a failure in the helper is the run's failure."""

import dataclasses
import json

import numpy as np
import pytest
from PIL import Image

from usvswarm import outputs, pipeline
from usvswarm.errors import ExportError
from usvswarm.scenario import load_scenario


@pytest.fixture(scope="module")
def short_run():
    sc = load_scenario("portsmouth")
    sc = sc.replace(sim=dataclasses.replace(sc.sim, t_max_s=40.0))
    plan = pipeline.plan_scenario(sc)
    return sc, plan


def _files(root):
    return sorted(str(p.relative_to(root)) for p in root.rglob("*") if p.is_file())


def test_forked_and_single_process_outputs_are_the_same(short_run, tmp_path, monkeypatch):
    sc, plan = short_run
    outs = {}
    for forked in (False, True):
        monkeypatch.setattr(outputs, "_second_process_pays", lambda f=forked: f)
        outs[forked] = pipeline.run_scenario(sc, tmp_path / str(forked), plan=plan)
    one, two = tmp_path / "False", tmp_path / "True"
    assert _files(one) == _files(two)
    assert "export/tracks.gpx" in _files(two) and "figures/separation.png" in _files(two)
    assert list(outs[True].files["figures"]) == list(outs[False].files["figures"]) == [
        "plan", "tracks", "formations", "speed_refs", "tracking", "separation",
        "shore_clearance", "cross_track"]
    for name in ("tracks", "separation", "shore_clearance", "cross_track"):
        a = np.asarray(Image.open(one / "figures" / f"{name}.png"))
        b = np.asarray(Image.open(two / "figures" / f"{name}.png"))
        assert a.shape == b.shape and np.array_equal(a, b), name
    ma = json.loads((one / "metrics.json").read_text())
    mb = json.loads((two / "metrics.json").read_text())
    for m in (ma, mb):
        for k in ("plan_wall_time_s", "sim_wall_time_s"):
            m.pop(k)
    assert ma == mb
    assert (two / "export" / "tracks.gpx").read_bytes() == (one / "export" / "tracks.gpx").read_bytes()


def test_a_failure_in_the_forked_helper_is_the_runs_failure(short_run, tmp_path, monkeypatch):
    sc, plan = short_run
    import usvswarm.export as export

    def broken(run_dir, *a, **k):
        raise ExportError(f"{run_dir}: broken on purpose")

    monkeypatch.setattr(export, "export_run", broken)  # the fork inherits the patch
    monkeypatch.setattr(outputs, "_second_process_pays", lambda: True)
    with pytest.raises(ExportError, match="broken on purpose"):
        pipeline.run_scenario(sc, tmp_path / "run", plan=plan)
