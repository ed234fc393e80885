"""Ray casting and laser model of the simulator against analytic geometry (and Listing 5.1)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from social_active_perception.sim.geometry.raycast import raycast, raycast_dense, segments_intersect
from social_active_perception.sim.lidar import LISTING_5_1, Laser, LaserConfig


def fan(n=626, a0=-1.80437970161, a1=1.80437970161):
    inc = (a1 - a0) / (n - 1)
    return a0, inc, n, a0 + inc * np.arange(n)


@pytest.mark.parametrize("impl", ["binned", "dense"])
def test_wall_at_known_distance(impl):
    """A wall x = 5 (|y| <= 20) seen from the origin: range = 5 / cos(theta); rays pointing away miss."""
    a0, inc, n, ang = fan()
    wall = np.array([[5.0, -20.0, 5.0, 20.0]])
    if impl == "binned":
        r = raycast([0.0, 0.0], a0, inc, n, wall, None, 25.0)
    else:
        r = raycast_dense([0.0, 0.0], ang, wall, None, 25.0)
    hit = np.abs(ang) < math.atan2(20.0, 5.0)
    np.testing.assert_allclose(r[hit], 5.0 / np.cos(ang[hit]), rtol=1e-12)
    assert np.all(np.isinf(r[~hit]))


def test_circle_tangent_rays():
    """Circle centre (4, 0), radius 0.5: rays with |theta| < asin(r/d) hit at d cos - sqrt(r^2 - d^2 sin^2);
    rays just outside the tangent miss, rays just inside hit near the tangent length sqrt(d^2 - r^2)."""
    d, rad = 4.0, 0.5
    tangent = math.asin(rad / d)
    a0, inc, n = -0.2, 0.4 / 4000, 4001
    ang = a0 + inc * np.arange(n)
    r = raycast([0.0, 0.0], a0, inc, n, None, np.array([[d, 0.0, rad]]))
    inside = np.abs(ang) < tangent - 1e-9
    outside = np.abs(ang) > tangent + 1e-9
    expected = d * np.cos(ang[inside]) - np.sqrt(rad ** 2 - (d * np.sin(ang[inside])) ** 2)
    np.testing.assert_allclose(r[inside], expected, rtol=1e-9)
    assert np.all(np.isinf(r[outside]))
    near_tangent = np.argmax(np.where(inside, np.abs(ang), -1.0))
    assert r[near_tangent] == pytest.approx(math.sqrt(d * d - rad * rad), abs=0.02)
    assert r[n // 2] == pytest.approx(d - rad, abs=1e-12)


def test_occlusion_order():
    """The nearest primitive along a ray wins: circle at 3 m hides part of the circle at 6 m, which hides the wall at 10 m."""
    a0, inc, n, ang = fan(n=1001, a0=-0.5, a1=0.5)
    circles = np.array([[6.0, 0.0, 0.6], [3.0, 0.0, 0.2]])
    wall = np.array([[10.0, -10.0, 10.0, 10.0]])
    r = raycast([0.0, 0.0], a0, inc, n, wall, circles)
    assert r[n // 2] == pytest.approx(2.8, abs=1e-12)
    shadow_near = np.abs(ang) < math.asin(0.2 / 3.0) - 1e-6
    assert np.all(r[shadow_near] < 3.0)
    only_far = (np.abs(ang) > math.asin(0.2 / 3.0) + 1e-6) & (np.abs(ang) < math.asin(0.6 / 6.0) - 1e-6)
    assert only_far.any() and np.all((r[only_far] > 5.4) & (r[only_far] < 6.0))
    free = np.abs(ang) > math.asin(0.6 / 6.0) + 1e-6
    np.testing.assert_allclose(r[free], 10.0 / np.cos(ang[free]), rtol=1e-12)
    # a segment in front of a circle hides it too
    r2 = raycast([0.0, 0.0], a0, inc, n, np.array([[2.0, -2.0, 2.0, 2.0]]), circles)
    np.testing.assert_allclose(r2, 2.0 / np.cos(ang), rtol=1e-12)


def test_beyond_range_is_inf_and_seam():
    """Hits farther than max_range are inf; a fan across +-pi (yaw = pi) still finds what is behind."""
    a0, inc, n, _ = fan()
    wall = np.array([[30.0, -50.0, 30.0, 50.0]])
    assert np.all(np.isinf(raycast([0.0, 0.0], a0, inc, n, wall, None, 25.0)))
    back = np.array([[-5.0, -0.5, -5.0, 0.5]])
    r = raycast([0.0, 0.0], a0 + math.pi, inc, n, back, np.array([[-3.0, 0.3, 0.1]]), 25.0)
    rd = raycast_dense([0.0, 0.0], a0 + math.pi + inc * np.arange(n), back, np.array([[-3.0, 0.3, 0.1]]), 25.0)
    assert np.isfinite(r).sum() > 10
    np.testing.assert_array_equal(np.isinf(r), np.isinf(rd))
    np.testing.assert_allclose(r[np.isfinite(r)], rd[np.isfinite(rd)], rtol=1e-12)


def test_sensor_inside_circle_does_not_see_it():
    a0, inc, n, _ = fan()
    r = raycast([0.0, 0.0], a0, inc, n, None, np.array([[0.05, 0.0, 0.3]]), 25.0)
    assert np.all(np.isinf(r))


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2 ** 31 - 1), yaw=st.floats(-7.0, 7.0), n=st.integers(2, 800),
       fov=st.floats(0.1, 2 * math.pi))
def test_binned_equals_dense_on_random_scenes(seed, yaw, n, fov):
    """Property: the angular-binning caster returns exactly what the dense reference does."""
    rng = np.random.default_rng(seed)
    seg = rng.uniform(-15, 15, (rng.integers(0, 40), 4))
    k = int(rng.integers(0, 60))
    circ = np.c_[rng.uniform(-12, 12, (k, 2)), rng.uniform(0.02, 1.0, k)]
    origin = rng.uniform(-3, 3, 2)
    a0 = yaw - fov / 2
    inc = fov / (n - 1)
    r1 = raycast(origin, a0, inc, n, seg, circ, 20.0)
    r2 = raycast_dense(origin, a0 + inc * np.arange(n), seg, circ, 20.0)
    np.testing.assert_array_equal(np.isinf(r1), np.isinf(r2))
    m = np.isfinite(r1)
    np.testing.assert_allclose(r1[m], r2[m], rtol=1e-9, atol=1e-12)


def test_segments_intersect_basic():
    walls = np.array([[0.0, -1.0, 0.0, 1.0]])
    hit = segments_intersect(np.array([[-1.0, 0.0], [-1.0, 2.0], [0.5, 0.0]]),
                             np.array([[1.0, 0.0], [1.0, 2.0], [2.0, 0.0]]), walls)
    assert hit[:, 0].tolist() == [True, False, False]


def test_listing_5_1_geometry():
    """Default laser = thesis Listing 5.1: 626 beams over +-1.80437970161 rad, increment 0.00577401509508."""
    c = LaserConfig()
    assert c.n_beams == 626
    assert c.angle_min == LISTING_5_1["angle_min"] == -1.80437970161
    assert c.angle_max == 1.80437970161
    assert c.angle_increment == pytest.approx(0.00577401509508, abs=1e-10)
    assert c.range_min == pytest.approx(0.05, abs=1e-9) and c.range_max == 25.0
    assert c.mount_x == 0.202 and c.rate_hz == 10.0 and c.frame_id == "base_laser_link"
    a = c.angles()
    assert a.shape == (626,) and a[0] == c.angle_min and a[-1] == pytest.approx(c.angle_max, abs=1e-12)


def test_laser_noise_inf_and_dropouts():
    """Gaussian noise with the configured sigma; no return / too close -> inf; dropouts at their rate."""
    laser = Laser(LaserConfig(noise_sigma=0.06, dropout_prob=0.0))
    rng = np.random.default_rng(0)
    true = np.full(200000, 5.0)
    m = laser.measure(true, rng)
    assert m.dtype == np.float32
    assert np.std(m - 5.0) == pytest.approx(0.06, rel=0.02)
    assert abs(float(np.mean(m - 5.0))) < 0.001
    special = laser.measure(np.array([np.inf, 0.01, 24.999]), None)
    assert np.isinf(special[0]) and np.isinf(special[1]) and special[2] == pytest.approx(24.999)
    drop = Laser(LaserConfig(noise_sigma=0.0, dropout_prob=0.25)).measure(true, rng)
    assert np.isinf(drop).mean() == pytest.approx(0.25, abs=0.01)


def test_laser_mount_offset_in_base_footprint():
    """base_laser_link sits 0.202 m ahead of base_footprint: a wall 3 m ahead of the base reads 2.798 m."""
    laser = Laser(LaserConfig(noise_sigma=0.0))
    r = laser.scan([1.0, 0.0, 0.0], np.array([[4.0, -5.0, 4.0, 5.0]]), np.zeros((0, 3)))
    assert r[313] == pytest.approx(2.798 / math.cos(laser.config.angles()[313]), abs=1e-5)
    pose = laser.sensor_pose([1.0, 2.0, math.pi / 2])
    np.testing.assert_allclose(pose, [1.0, 2.202, math.pi / 2], atol=1e-12)


@pytest.mark.parametrize("bad", [{"n_beams": 1}, {"angle_min": 1.0, "angle_max": 0.5}, {"range_min": -1},
                                 {"noise_sigma": -0.1}, {"dropout_prob": 2.0}])
def test_laser_config_rejects_bad_values(bad):
    with pytest.raises(ValueError):
        LaserConfig(**bad)


def test_wall_and_circles_ranges_exact():
    from social_active_perception.sim.geometry.raycast import wall_and_circles_ranges

    r = wall_and_circles_ranges(np.array([0.0, 0.5, 1.6]), 4.0, [(1.0, 0.0, 0.06)])
    assert r.dtype == np.float32
    np.testing.assert_allclose(r[:2], [0.94, 4.0 / np.cos(0.5)], rtol=1e-6)  # leg front, wall
    assert np.isinf(r[2])  # beyond 90 deg: behind the wall's line
    far = wall_and_circles_ranges(np.array([1.5]), 4.0, None, max_range=25.0)
    assert np.isinf(far[0])  # 4 / cos(1.5) = 56.5 m > 25 m
