"""Traffic maths: CPA, encounter sectors, ship domain distances, shuttle motion, params."""

import math

import numpy as np
import pytest

from usvswarm.errors import ScenarioError
from usvswarm.params.traffic import ShipSpec, TrafficSection
from usvswarm.traffic.domain import domain_table, ellipse_distance, ship_repulsion
from usvswarm.traffic.encounter import Encounter, bearings_deg, classify, cpa
from usvswarm.traffic.ships import ScriptedShip, nautical_to_math_rad


def test_cpa_analytic_crossing_and_parallel():
    # own north at 1 m/s from the origin, ship west at 1 m/s from (100, 100): meet at (0, 100)
    t, d = cpa([0.0, 0.0], [0.0, 1.0], [100.0, 100.0], [-1.0, 0.0])
    assert t == pytest.approx(100.0) and d == pytest.approx(0.0, abs=1e-9)
    # parallel, same velocity: no relative motion, t = 0, d = present range
    t, d = cpa([0.0, 0.0], [1.0, 0.0], [0.0, 30.0], [1.0, 0.0])
    assert t == 0.0 and d == pytest.approx(30.0)
    # head-on with 20 m lateral offset: CPA 20 m at t = 50 s
    t, d = cpa([0.0, 0.0], [0.0, 1.0], [20.0, 100.0], [0.0, -1.0])
    assert t == pytest.approx(50.0) and d == pytest.approx(20.0)
    # vectorised over leading axes
    t, d = cpa(np.zeros((3, 2)), [[0.0, 1.0]] * 3, [[0, 10], [0, 20], [0, -10]], [[0, -1.0]] * 3)
    np.testing.assert_allclose(t, [5.0, 10.0, -5.0])


def _enc(own_heading_deg, ship_bearing_deg, ship_course_deg, u_own=1.0, u_ship=1.0):
    """Classify a ship at 100 m on a nautical bearing, both courses nautical."""
    b = math.radians(90 - ship_bearing_deg)
    p_ship = 100.0 * np.array([math.cos(b), math.sin(b)])
    beta, alpha = bearings_deg([0.0, 0.0], nautical_to_math_rad(own_heading_deg), p_ship,
                               nautical_to_math_rad(ship_course_deg))
    return Encounter(int(classify(beta, alpha, u_own, u_ship)))


@pytest.mark.parametrize("case, expected", [
    ((0, 0, 180), Encounter.HEAD_ON),
    ((0, 10, 190), Encounter.HEAD_ON),  # both angles 10 deg < 13 deg
    ((0, 45, 270), Encounter.CROSSING_GIVE_WAY),  # ship on our starboard bow heading west
    ((0, 315, 90), Encounter.CROSSING_STAND_ON),  # the mirror
    ((0, 0, 0, 1.0, 0.5), Encounter.OVERTAKING),  # slower ship dead ahead, same course
    ((0, 180, 0, 0.5, 1.0), Encounter.OVERTAKEN),
    ((0, 90, 90), Encounter.NONE),  # abeam, same course: no situation
    ((0, 45, 270, 1.0, 0.0), Encounter.STATIC),
    ((90, 90, 270), Encounter.HEAD_ON),  # rotation invariance
    ((90, 135, 0), Encounter.CROSSING_GIVE_WAY),
])
def test_sector_classification(case, expected):
    assert _enc(*case) is expected


def test_sector_boundaries():
    # head-on boundary: 13 deg is not head-on (strict), 12.9 is
    assert classify(12.9, -12.9, 1, 1) == Encounter.HEAD_ON
    assert classify(13.0, -13.0, 1, 1) == Encounter.CROSSING_GIVE_WAY  # alpha = -13 inclusive
    assert classify(112.5, -13.0, 1, 1) == Encounter.CROSSING_GIVE_WAY  # beta 112.5 inclusive
    assert classify(112.6, -13.0, 1, 1) != Encounter.CROSSING_GIVE_WAY
    # overtaking: own abaft the ship's beam, strictly beyond 112.5 deg
    assert classify(0.0, 112.6, 2, 1) == Encounter.OVERTAKING
    assert classify(0.0, 112.5, 2, 1) != Encounter.OVERTAKING
    assert Encounter.HEAD_ON.gives_way and Encounter.OVERTAKEN.stands_on
    assert Encounter.CROSSING_GIVE_WAY.label == "crossing-give-way"


def test_ellipse_distance_against_sampled_boundary():
    rng = np.random.default_rng(1)
    a, b = 16.0, 5.0
    pts = rng.uniform(-60, 60, (200, 2))
    th = np.linspace(0, 2 * np.pi, 200001)
    bnd = np.column_stack([a * np.cos(th), b * np.sin(th)])
    brute = np.min(np.hypot(pts[:, None, 0] - bnd[None, :, 0], pts[:, None, 1] - bnd[None, :, 1]), axis=1)
    inside = (pts[:, 0] / a) ** 2 + (pts[:, 1] / b) ** 2 <= 1
    d = ellipse_distance(pts, a, b)
    np.testing.assert_allclose(d[~inside], brute[~inside], atol=2e-3)
    assert np.all(d[inside] == 0)
    # swapped axes (b > a) work too
    np.testing.assert_allclose(ellipse_distance(pts[:, ::-1], b, a), d, atol=1e-9)


def test_domain_repulsion_pushes_out_and_only_inside():
    dom = domain_table([32.0], [10.0])  # a = 128, b = 51.2 under way
    ship = np.array([[0.0, 0.0, 0.0, 3.0]])  # heading east
    sr, hr, inside = ship_repulsion([[0.0, 20.0], [0.0, 80.0]], ship, dom, 1.0,
                                    speed_ref=[1.0, 1.0], heading_ref=[-math.pi / 2] * 2)
    assert inside.tolist() == [True, False]
    assert math.sin(hr[0]) > 0  # the one inside heads away (north), no longer towards the ship
    assert hr[1] == pytest.approx(-math.pi / 2) and sr[1] == 1.0  # outside: untouched
    # at rest the domain shrinks to the hull grown by half a length
    sr, hr, inside = ship_repulsion([[0.0, 30.0]], ship * [1, 1, 1, 0], dom, 1.0, [1.0], [0.0])
    assert not inside[0]


def test_shuttle_there_and_back_every_repeat():
    s = ScriptedShip("f", 32, 10, 2.0, np.array([[0.0, 0.0], [100.0, 0.0]]), depart_s=10.0,
                     repeat_s=200.0)
    st = s.states([0.0, 10.0, 35.0, 60.0, 85.0, 110.0, 150.0, 235.0])
    np.testing.assert_allclose(st[:, 0], [0, 0, 50, 100, 50, 0, 0, 50])
    np.testing.assert_allclose(st[:, 3], [0, 2, 2, 2, 2, 0, 0, 2])  # waits at the first point
    assert st[2, 2] == pytest.approx(0.0) and abs(st[4, 2]) == pytest.approx(math.pi)
    with pytest.raises(ScenarioError, match="'f'.*repeat_s"):
        ScriptedShip("f", 32, 10, 2.0, np.array([[0.0, 0.0], [300.0, 0.0]]), repeat_s=200.0)


def test_constant_course_ship_and_one_way_route():
    s = ScriptedShip("c", 100, 20, 5.0, np.array([[0.0, 0.0]]), course_rad=nautical_to_math_rad(90))
    np.testing.assert_allclose(s.states([0, 10])[:, :2], [[0, 0], [50, 0]], atol=1e-9)
    w = ScriptedShip("w", 10, 3, 1.0, np.array([[0.0, 0.0], [0.0, 10.0], [10.0, 10.0]]))
    st = w.states([5.0, 15.0, 100.0])
    np.testing.assert_allclose(st[:, :2], [[0, 5], [5, 10], [10, 10]])
    assert st[2, 3] == 0.0  # moored at the last waypoint


@pytest.mark.parametrize("kw, match", [
    ({"length_m": 0.0}, "ship 'x': length_m must be > 0"),
    ({"beam_m": -1.0}, "ship 'x': beam_m must be > 0"),
    ({"speed_mps": -0.1}, "ship 'x': speed_mps must be >= 0"),
    ({"start_m": None, "waypoints_m": None}, "ship 'x': give waypoints"),
    # found by fuzzing: a 1e30 m hull overflowed the domain geometry (RuntimeWarnings)
    ({"length_m": 1e30}, "ship 'x': length_m must be <= 1000, got 1e"),
    ({"beam_m": 2000.0}, "ship 'x': beam_m must be <= 1000"),
    ({"speed_mps": 1e300}, "ship 'x': speed_mps must be <= 100"),
])
def test_ship_spec_errors_name_ship_and_key(kw, match):
    base = {"name": "x", "length_m": 10.0, "beam_m": 3.0, "speed_mps": 1.0, "start_m": (0.0, 0.0),
            "course_deg": 0.0}
    base.update(kw)
    with pytest.raises(ValueError, match=match):
        ShipSpec(**base)
    assert ShipSpec("anchored", 10.0, 3.0, 0.0, start_m=(0.0, 0.0)).speed_mps == 0.0


@pytest.mark.parametrize("kw, match", [
    # found by fuzzing: numpy's "Maximum allowed size exceeded" and a 2 TiB allocation
    ({"horizon_s": 1e30}, r"horizon_s / horizon_step_s = 1e\+30 / 5 s is 2e\+29 prediction"),
    ({"horizon_step_s": 1e-9}, "3e\\+11 prediction samples, more than 10,000"),
    ({"course_offsets_deg": tuple(0.001 * i for i in range(5000))},
     "5000 x 3 = 15,000 candidate manoeuvres"),
])
def test_traffic_section_bounds_the_sbmpc_grid(kw, match):
    with pytest.raises(ValueError, match=match):
        TrafficSection(**kw)


def test_traffic_section_defaults_cite_sbmpc_grid():
    t = TrafficSection()
    assert len(t.course_offsets_deg) == 13 and t.speed_factors == (0.0, 0.5, 1.0)
    assert t.horizon_s == 300.0 and not t.has_traffic


def test_imazu_ships_back_traced_to_one_cpa_and_cases_parsed():
    from usvswarm.imazu import IMAZU_CASES, TCPA_S, case_scenario, parse_cases
    from usvswarm.pipeline import resolve_map
    from usvswarm.traffic.ships import resolve_ship

    assert len(IMAZU_CASES) == 22 and parse_cases("1-3,7") == [1, 2, 3, 7]
    with pytest.raises(ScenarioError, match="--cases"):
        parse_cases("0-30")
    sc = case_scenario(13, 3)
    grid = resolve_map(sc.map)
    p_cpa = np.array(sc.path.waypoints_m[0]) + [0.0, TCPA_S * sc.guidance.speed_mps]
    for spec in sc.traffic.ships:
        st = resolve_ship(spec, grid, "imazu").states([TCPA_S])[0]
        np.testing.assert_allclose(st[:2], p_cpa, atol=1e-6)


def test_ship_distance_series_is_hull_to_nearest_usv_and_domain_beyond_hull():
    """The figure's numbers (traffic.metrics.ship_distance_series): a 20 m x 6 m ship at the
    origin heading east, USVs ahead and abeam; absent instants are NaN."""
    from types import SimpleNamespace

    from usvswarm.traffic.metrics import ship_distance_series

    states = np.array([[[0.0, 0.0, 0.0, 5.0]], [[0.0, 0.0, 0.0, 5.0]], [[np.nan] * 4]])
    pos = np.array([[[50.0, 0.0], [0.0, 40.0]], [[0.0, 13.0], [80.0, 80.0]], [[0.0, 0.0], [1.0, 1.0]]])
    rec = SimpleNamespace(states=states, lengths_m=np.array([20.0]), beams_m=np.array([6.0]),
                          domain_ab_m=np.array([[100.0, 40.0, 30.0, 10.0]]))
    d, abeam, ahead = ship_distance_series(SimpleNamespace(positions=pos, extras={"traffic": rec}))
    assert d.shape == (3, 1)
    np.testing.assert_allclose(d[:2, 0], [40.0 - 3.0, 13.0 - 3.0], atol=1e-9)  # abeam nearer
    assert np.isnan(d[2, 0])
    np.testing.assert_allclose(abeam[:2, 0], [40.0 - 3.0] * 2)
    np.testing.assert_allclose(ahead[:2, 0], [100.0 - 10.0] * 2)
