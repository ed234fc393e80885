"""World files: the shipped worlds (thesis 4.4, 5.9, 6.2), schema validation errors, rasterisation."""
from __future__ import annotations

import os

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from social_active_perception.sim.geometry.raycast import raycast
from social_active_perception.sim.simulator import Simulator, rasterize
from social_active_perception.sim.world import WorldError, load_world, shipped_worlds, world_from_dict

LAB = ["lab_only_obstacles", "lab_group_vs_single", "lab_queue", "lab_occlusion_target", "lab_occlusion_object",
       "lab_double_occlusion"]
EXPECTED = set(LAB) | {"airport_terminal", "crowded_people_only", "no_people", "simple_office"}


def test_all_worlds_shipped_and_valid():
    assert EXPECTED <= set(shipped_worlds())
    for name in shipped_worlds():
        sim = Simulator.from_world(name, seed=0)
        assert sim.world.name == name
        assert np.isfinite(sim.scan()).any()


def test_airport_terminal_thesis_5_9():
    """More than forty moving agents, queues, groups, standing people, vending machines, a private room."""
    w = load_world("airport_terminal")
    assert w.n_moving > 40
    kinds = {p.kind for p in w.people}
    assert {"standing", "queue", "group", "walking"} <= kinds
    assert {"vending_machine", "counter", "bench"} <= {o.kind for o in w.obstacles}
    sim = Simulator(w, seed=1)
    assert int(sim.peds.walking.sum()) > 40 and len(sim.people()) > 80


@pytest.mark.parametrize("name", LAB)
def test_lab_configurations_in_test_area(name):
    """Thesis 6.1: the test area is 7.85 m x 2.55 m."""
    w = load_world(name)
    pts = np.vstack(w.walls)
    assert pts.max(axis=0) - pts.min(axis=0) == pytest.approx([7.85, 2.55])


def test_lab_contents_thesis_6_2():
    kinds = {n: sorted(o.kind for o in load_world(n).obstacles) for n in LAB}
    people = {n: len(load_world(n).people) for n in LAB}
    assert kinds["lab_only_obstacles"] == ["bin", "cone", "cone", "pole", "small_desk"] and people["lab_only_obstacles"] == 0
    assert people["lab_group_vs_single"] == 3
    assert sorted(p.kind for p in load_world("lab_group_vs_single").people) == ["group", "group", "standing"]
    assert [p.kind for p in load_world("lab_queue").people] == ["queue"] * 3
    assert kinds["lab_occlusion_target"] == ["small_desk"] and people["lab_occlusion_target"] == 1
    assert kinds["lab_occlusion_object"] == ["pole", "small_desk"] and people["lab_occlusion_object"] == 0
    assert kinds["lab_double_occlusion"] == ["pole", "small_desk"] and people["lab_double_occlusion"] == 1


def _visible_beams(sim):
    """Beams (noise-free) that hit each leg (N, 2) from the start pose."""
    lc = sim.laser.config
    lc.noise_sigma = 0.0
    r = sim.scan()
    lp = sim.laser_pose()
    ps = sim.people()
    out = np.zeros((len(ps), 2), dtype=int)
    for i in range(len(ps)):
        for k in range(2):
            rl = raycast(lp[:2], lp[2] + lc.angle_min, lc.angle_increment, lc.n_beams, None,
                         np.array([[*ps.legs[i, k], ps.leg_radii[i, k]]]), lc.range_max)
            m = np.isfinite(rl)
            out[i, k] = int(np.sum(np.abs(r[m] - rl[m]) < 1e-4))
    return out


def test_lab_occlusions_from_start_pose():
    """Thesis 6.2 (3), (4), (6): which legs the laser sees from the start pose."""
    q = _visible_beams(Simulator.from_world("lab_queue"))
    assert q[0].min() >= 5  # the nearest person is fully visible
    for i in (1, 2):  # one leg of each person behind is hidden, the other seen
        assert q[i].min() == 0 and q[i].max() >= 3
    t = _visible_beams(Simulator.from_world("lab_occlusion_target"))
    assert t[0, 1] == 0 and t[0, 0] >= 3  # right leg behind the desk, left leg visible
    d = _visible_beams(Simulator.from_world("lab_double_occlusion"))
    full = _visible_beams(Simulator(world_from_dict({**yaml.safe_load(open(load_world("lab_double_occlusion").source)),
                                                     "obstacles": []})))
    assert d[0, 1] == 0 and 0 < d[0, 0] < full[0, 0]  # right hidden, left partly hidden by the pole


# --------------------------------------------------------------------------- errors

BASE = """name: t
bounds: [0, 0, 10, 10]
robot:
  start: [1, 1, 0]
walls:
  - [[0, 5], [4, 5]]
"""


@pytest.mark.parametrize("text, line, key, problem", [
    ("bounds: [0, 0, 10, 10]\n", None, "<top>", "missing key 'name'"),
    ("name: t\nbounds: [0, 0, -1, 10]\n", 2, "bounds", "xmax > xmin"),
    ("name: t\nbounds: [0, 0, 10, 10]\ncolour: red\n", 3, "colour", "unknown key"),
    (BASE + "obstacles:\n  - {kind: pole, center: [3, 3], radious: 0.1}\n", 8, "obstacles[0].radious", "unknown key"),
    (BASE + "obstacles:\n  - {kind: spaceship, center: [3, 3]}\n", 8, "obstacles[0].kind", "explicit 'shape'"),
    (BASE + "obstacles:\n  - {kind: box, center: [3, 3], size: [1, -2]}\n", 8, "obstacles[0].size[1]", "> 0"),
    (BASE + "people:\n  - {kind: walking, waypoints: [[1, 1]]}\n", 8, "people[0].waypoints", "at least 2 points"),
    (BASE + "people:\n  - kind: walking\n    waypoints: [[2, 2], [2, 8]]\n", 9, "people[0].waypoints[0]",
     "crosses a wall"),
    (BASE + "people:\n  - {kind: standing, position: [20, 1]}\n", 8, "people[0]", "outside bounds"),
    (BASE + "people:\n  - {kind: sitting, position: [2, 1]}\n", 8, "people[0].kind", "expected one of"),
    (BASE + "people:\n  - {kind: standing, position: [2, 1], positions: [[2, 2]]}\n", 8, "people[0]", "exactly one"),
    (BASE + "people:\n  - {kind: crowd, count: 3}\n", 8, "people[0]", "missing key 'area'"),
    (BASE.replace("[1, 1, 0]", "[1, 4.9, 0]"), 4, "robot.start", "footprint"),
    (BASE + "resolution: fine\n", 7, "resolution", "expected a number"),
    ("name: t\nbounds: [0, 0, 10, 10]\nwalls:\n  - [[0, 0], [0, 0]]\n", 4, "walls[0]", "zero-length"),
    ("name: t\nbounds: [0, 0\n", 3, "<yaml>", "not valid YAML"),
])
def test_world_errors_name_file_line_key_and_problem(tmp_path, text, line, key, problem):
    path = os.path.join(str(tmp_path), "bad_world.yaml")
    with open(path, "w") as f:
        f.write(text)
    with pytest.raises(WorldError) as err:
        load_world(path)
    msg = str(err.value)
    assert msg.startswith(path + (":%d:" % line if line else ":")), msg
    assert (": %s: " % key) in msg, msg
    assert problem in msg, msg


def test_missing_world_file():
    with pytest.raises(WorldError, match="no such world"):
        load_world("does_not_exist")


_scalars = st.one_of(st.none(), st.booleans(), st.integers(-5, 30), st.floats(allow_nan=True, allow_infinity=True),
                     st.text(max_size=5))
_values = st.recursive(_scalars, lambda c: st.one_of(st.lists(c, max_size=4),
                                                     st.dictionaries(st.text(max_size=6), c, max_size=4)),
                       max_leaves=12)
_keys = st.sampled_from(["name", "bounds", "robot", "walls", "obstacles", "people", "resolution", "x"])


@settings(max_examples=150, deadline=None)
@given(st.dictionaries(_keys, _values, max_size=6))
def test_bad_input_raises_only_world_error(data):
    """Property: any malformed mapping fails with WorldError (never a TypeError/KeyError/IndexError)."""
    try:
        world_from_dict(data, source="fuzz.yaml")
    except WorldError as exc:
        assert str(exc).startswith("fuzz.yaml")


# --------------------------------------------------------------------------- occupancy grid

def test_rasterize_known_geometry():
    w = world_from_dict({"name": "g", "bounds": [-1.0, -1.0, 4.0, 3.0], "robot": {"start": [3.0, 2.0, 0.0]},
                         "walls": [[[0.0, 1.0], [2.0, 1.0]]],
                         "obstacles": [{"kind": "pole", "center": [3.05, 0.05]},
                                       {"kind": "box", "center": [0.5, -0.5], "size": [0.4, 0.2]}]})
    g = rasterize(w, 0.1)
    assert g.data.dtype == np.int8 and g.shape == (40, 50)
    assert g.origin == (-1.0, -1.0)
    row = int((1.0 + 1.0) / 0.1)  # y = 1.0 lies on the border of rows 19/20; the wall marks row 20
    assert np.all(g.data[row, 10:30] == 100) and np.all(g.data[row, 31:] == 0)
    assert g.data[int(1.05 / 0.1), int(4.05 / 0.1)] == 100  # the pole's cell
    box = g.data[4:7, 12:18]
    assert box.min() == 100  # cells inside the 0.4 x 0.2 box centred at (0.5, -0.5)
    assert int((g.data == 100).sum()) < 60
    sim = Simulator(w, seed=0)
    assert sim.occupancy_grid(0.1) is sim.occupancy_grid(0.1)
    assert sim.occupancy_grid().resolution == 0.05
