"""SB-MPC decisions, COLREGs runs, AIS replay, one-line errors and no-traffic bit-identity."""

import dataclasses
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from usvswarm.errors import ScenarioError
from usvswarm.params.traffic import ShipSpec, TrafficSection
from usvswarm.traffic.encounter import Encounter
from usvswarm.traffic.sbmpc import SbMpc

SRC = str(Path(__file__).resolve().parents[2] / "src")


def _mpc(ship_len=20.0):
    s = np.linspace(0.0, 2000.0, 2001)
    return SbMpc(TrafficSection(), [ship_len], [5.0], s, np.zeros_like(s), s, np.full_like(s, math.pi / 2),
                 None, 1.0, 1.0)


def test_sbmpc_head_on_turns_to_starboard():
    mpc = _mpc()
    ship = np.array([[0.0, 500.0, -math.pi / 2, 1.0]])  # dead ahead, reciprocal course
    d = mpc.decide(0.0, [0.0, 0.0], [0.0, 1.0], 0.0, 12.0, ship)
    assert Encounter(int(d.encounters[0])) is Encounter.HEAD_ON
    assert d.offset_deg >= 30.0 or d.speed_factor < 1.0  # Rule 8: large, to starboard, or slow
    assert d.offset_deg >= 0.0  # never to port in a head-on (Rule 14)
    assert math.isnan(d.course_rad) or math.cos(d.course_rad) > 0  # heading east of north


def test_sbmpc_stand_on_keeps_course_until_action_is_necessary():
    mpc = _mpc()
    # ship on our port bow heading east, collision course at (0, 300) in 300 s: we stand on
    ship = np.array([[-300.0, 300.0, 0.0, 1.0]])
    d = mpc.decide(0.0, [0.0, 0.0], [0.0, 1.0], 0.0, 12.0, ship)
    assert Encounter(int(d.encounters[0])) is Encounter.CROSSING_STAND_ON
    assert d.nominal
    # the same geometry 20 s from collision: now the swarm must act (Rule 17(b))
    ship = np.array([[-20.0, 300.0, 0.0, 1.0]])
    d = mpc.decide(280.0, [0.0, 280.0], [0.0, 1.0], 280.0, 12.0, ship)
    assert not d.nominal


def test_sbmpc_nominal_without_ships_and_beyond_sensor_range():
    mpc = _mpc()
    far = np.array([[0.0, 5000.0, -math.pi / 2, 5.0]])
    assert mpc.decide(0.0, [0.0, 0.0], [0.0, 1.0], 0.0, 12.0, far).nominal
    assert mpc.decide(0.0, [0.0, 0.0], [0.0, 1.0], 0.0, 12.0, np.full((1, 4), np.nan)).nominal


def test_crossing_ship_swarm_keeps_clear_and_paper_law_collides():
    from usvswarm.imazu import run_case

    on, _ = run_case(2, 3, True)  # a ship from starboard crossing ahead: we give way
    off, _ = run_case(2, 3, False)
    assert on["ship_collisions"] == 0 and on["min_ship_distance_m"] > 20.0
    assert on["arrived"]
    ship = on["ships"][0]
    first = ship["encounters"][0]
    assert first["type"] == "crossing-give-way" and first["first_action_s"] is not None
    assert first["compliant"]
    assert off["ship_collisions"] > 0 and not off["ships"][0]["compliant"]


def test_no_traffic_bit_identical_and_colregs_off_ignores_ships():
    from usvswarm.pipeline import plan_scenario, simulate_scenario
    from usvswarm.scenario import load_scenario

    base = load_scenario("narrow-passage")
    base = base.replace(sim=dataclasses.replace(base.sim, t_max_s=120.0))
    plan = plan_scenario(base)
    r0 = simulate_scenario(base, plan)
    ship = ShipSpec("s", 20.0, 5.0, 1.0, start_m=tuple(plan.path.position(60.0)), course_deg=90.0)
    off = base.replace(traffic=TrafficSection(colregs=False, ships=(ship,)))
    r1 = simulate_scenario(off, plan)
    assert np.array_equal(r0.positions, r1.positions) and np.array_equal(r0.heading_ref, r1.heading_ref)
    assert "traffic" not in r0.extras and r1.extras["traffic"].states.shape == (len(r1.t), 1, 4)


def _cli(*args, cwd=None):
    env = {"PYTHONPATH": SRC, "MPLBACKEND": "Agg", "PATH": "/usr/bin:/bin"}
    return subprocess.run([sys.executable, "-m", "usvswarm.cli", *args], capture_output=True,
                          text=True, env=env, cwd=cwd, timeout=600)


@pytest.mark.parametrize("ship, needle", [
    ('length_m = -3.0\nbeam_m = 5.0\nspeed_mps = 1.0\nstart_m = [100.0, 100.0]\ncourse_deg = 0.0',
     "length_m must be > 0"),
    ('length_m = 30.0\nbeam_m = 5.0\nspeed_mps = -1.0\nstart_m = [100.0, 100.0]\ncourse_deg = 0.0',
     "speed_mps must be >= 0"),
    ('length_m = 30.0\nbeam_m = 5.0\nspeed_mps = 1.0\nwaypoints_m = [[100.0, 100.0], [99999.0, 5.0]]',
     "waypoints_m [99999.0, 5.0] is off the map"),
])
def test_bad_ship_is_one_line_exit_2(tmp_path, ship, needle):
    f = tmp_path / "bad.toml"
    f.write_text('[map]\nsource = "open-water"\nsize_px = [100, 100]\n[path]\n'
                 'waypoints_m = [[20.0, 20.0], [300.0, 300.0]]\n[sim]\nt_max_s = 5.0\n'
                 f'[[traffic.ships]]\nname = "boaty"\n{ship}\n')
    r = _cli("run", str(f), "--out", str(tmp_path / "o"))
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and "boaty" in lines[0]


# -- AIS -----------------------------------------------------------------------------------
def _tag(t, sentence):
    body = f"c:{int(t)}"
    cs = 0
    for ch in body:
        cs ^= ord(ch)
    return f"\\{body}*{cs:02X}\\{sentence}"


def _log(grid, n=5, bad=()):
    import pyais

    lines = []
    for k in range(n):
        lon, lat = grid.xy_to_lonlat(1000.0 + 30.0 * k, 1000.0)
        msg = {"type": 1, "mmsi": 235000001, "lon": float(lon), "lat": float(lat), "speed": 5.8,
               "course": 90.0, "heading": 90}
        lines.append(_tag(1_700_000_000 + 10 * k, pyais.encode_dict(msg, talker_id="AI",
                                                                   sentence_type="VDM")[0]))
    st = pyais.encode_dict({"type": 5, "mmsi": 235000001, "shipname": "SPIRIT", "to_bow": 20,
                            "to_stern": 12, "to_port": 5, "to_starboard": 5},
                           talker_id="AI", sentence_type="VDM")
    lines += [_tag(1_700_000_001, s) for s in st]
    lines.insert(2, "1700000025 " + lines[1].split("\\")[-1])  # receiver prefix time
    lines += list(bad)
    return "\n".join(lines) + "\n"


def test_ais_round_trip_and_malformed_counting(tmp_path, capsys):
    from usvswarm.maps.coastline import portsmouth
    from usvswarm.traffic.ais import load_ais, load_ais_traffic

    g = portsmouth()
    f = tmp_path / "log.nmea"
    f.write_text(_log(g, bad=["junk line", "!AIVDM,1,1,,A,zzzz,0*00", "!AIVDM,1,1,,A,13P7@hOP1"]))
    ships, skipped = load_ais(f, g)
    assert skipped == 3 and len(ships) == 1
    s = ships[0]
    assert s.name == "SPIRIT" and s.length_m == 32.0 and s.beam_m == 10.0
    st = s.states([0.0, 15.0, 40.0, 41.0])
    np.testing.assert_allclose(st[:3, 0], [1000.0, 1045.0, 1120.0], atol=0.5)  # interpolated
    assert st[1, 3] == pytest.approx(5.8 * 1852 / 3600, rel=1e-2) and abs(st[1, 2]) < 1e-2
    assert np.isnan(st[3, 0])  # after the last report: absent
    load_ais_traffic(f, g)
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "skipped 3" in err[0]


def test_ais_without_position_is_an_error(tmp_path):
    from usvswarm.maps.coastline import portsmouth
    from usvswarm.traffic.ais import load_ais

    f = tmp_path / "none.nmea"
    f.write_text("garbage\n!AIVDM,1,1,,A,13P7,0*00\n")
    with pytest.raises(ScenarioError, match="no decodable AIS position"):
        load_ais(f, portsmouth())
