"""The 1000-USV open-water scenario runs end to end (shortened here), figures and animation."""

import dataclasses

import numpy as np

from usvswarm.pipeline import run_scenario
from usvswarm.scenario import load_scenario


def test_thousand_usvs_end_to_end(tmp_path):
    sc = load_scenario("open-water-1000")
    assert sc.initial.n_vehicles == 1000
    sc = sc.replace(sim=dataclasses.replace(sc.sim, t_max_s=60.0))
    out = run_scenario(sc, tmp_path / "run", animate=True)
    m = out.metrics
    assert m["n_vehicles"] == 1000 and m["collisions"] == 0 and m["near_misses"] == 0
    assert np.isfinite(out.result.positions).all()
    for name in ["tracks", "speed_refs", "tracking", "separation", "cross_track"]:
        assert (tmp_path / "run" / "figures" / f"{name}.png").stat().st_size > 5000
    gif = tmp_path / "run" / "figures" / "swarm.gif"
    assert gif.read_bytes()[:6] in (b"GIF87a", b"GIF89a")
    assert (tmp_path / "run" / "report.html").is_file()
