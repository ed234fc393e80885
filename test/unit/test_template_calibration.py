"""Template calibration (thesis Alg 6, 8): recovers the simulator's leg radius distribution."""
from __future__ import annotations

import os

import numpy as np
import pytest
import yaml

from social_active_perception.perception import calibration as cal
from social_active_perception.perception import leg_classifier as lc
from social_active_perception.sim.simulator import load_sim_config


def test_clipped_normal_moments_match_monte_carlo():
    mu, sd = cal.clipped_normal_moments(0.0666, 0.0541, 0.04, 0.10)
    x = np.clip(np.random.default_rng(1).normal(0.0666, 0.0541, 400000), 0.04, 0.10)
    assert mu == pytest.approx(x.mean(), abs=2e-4)
    assert sd == pytest.approx(x.std(), abs=2e-4)
    # wide limits: the normal itself
    assert cal.clipped_normal_moments(1.0, 0.5, -50, 50) == pytest.approx((1.0, 0.5), abs=1e-9)


def test_per_leg_radii_is_one_median_per_leg():
    r = cal.per_leg_radii([0.05, 0.07, 0.06, 0.09, 0.08], [3, 1, 3, 1, 3])
    np.testing.assert_allclose(r, [0.08, 0.06])  # leg 1: median(0.07, 0.09); leg 3: median(0.05, 0.06, 0.08)


def test_leg_groups_from_truth_keeps_only_single_leg_groups():
    # two arcs of circles (r = 0.07 at 2 m) and a wall segment; legs are the two circles
    ang = np.linspace(-0.3, 0.3, 400)
    cs = [(2.0, -0.4, 0.07), (2.0, 0.4, 0.07)]
    r = np.full(ang.size, np.inf)
    for cx, cy, rad in cs:
        d = np.stack([np.cos(ang), np.sin(ang)], 1)
        b = d @ np.array([cx, cy])
        disc = b * b - (cx * cx + cy * cy - rad * rad)
        hit = disc >= 0
        r[hit] = np.minimum(r[hit], b[hit] - np.sqrt(disc[hit]))
    wall = (ang > -0.05) & (ang < 0.05)
    r[wall] = 3.0
    params = lc.PRESETS["adaptive"]
    out = lc.classify_scan(r, ang[0], ang[1] - ang[0], 0.01, 20.0, params)
    gi, li = cal.leg_groups_from_truth(out, np.array([[c[0], c[1]] for c in cs]), np.array([0.07, 0.07]), 0.01)
    assert sorted(li.tolist()) == [0, 1]
    np.testing.assert_allclose(out.radii[gi], 0.07, atol=2e-3)  # circumcircle on exact arcs


def test_calibration_recovers_the_simulated_leg_radius_distribution():
    """Noise-free ray casting, crowded_people_only (thesis 4.2): (mu_r, sigma_r) per leg ~ the draw."""
    res = cal.radii_from_sim("crowded_people_only", seeds=range(14), scans_per_seed=6,
                             rng=np.random.default_rng(0), laser_noise=0.0)
    radii = cal.per_leg_radii(res["radii"], res["leg_ids"])
    assert radii.size > 300
    mu, sigma = lc.template_parameters(radii)
    drawn = res["person_radii"]
    # the people actually drawn by these seeds ...
    assert mu == pytest.approx(drawn.mean(), abs=0.002)
    assert sigma == pytest.approx(drawn.std(), abs=0.002)
    # ... and the simulator's distribution, N(0.0666, 0.0541) clipped to [0.04, 0.10]
    pc = load_sim_config().people
    ref_mu, ref_sd = cal.clipped_normal_moments(pc.leg_radius_mean, pc.leg_radius_sigma,
                                                pc.leg_radius_min, pc.leg_radius_max)
    assert mu == pytest.approx(ref_mu, abs=0.004)
    assert sigma == pytest.approx(ref_sd, abs=0.004)
    # every matched group is exact on noise-free arcs (circumcircle)
    np.testing.assert_allclose(res["radii"], res["true_radii"], atol=1e-3)


def test_thesis_fit_overestimates_on_exact_arcs():
    """Eq 4.1-4.4 puts the centre on the normal through the middle point: biased on real arcs."""
    res = cal.radii_from_sim("crowded_people_only", seeds=range(4), scans_per_seed=4,
                             rng=np.random.default_rng(0), laser_noise=0.0, circle_fit="thesis")
    assert np.median(res["radii"] - res["true_radii"]) > 0.0


def test_calibrate_command_writes_yaml_and_protects_the_node_config(tmp_path):
    out = tmp_path / "tmpl.yaml"
    cal.main(["--seeds", "3", "--scans-per-seed", "3", "--out", str(out)])
    data = yaml.safe_load(out.read_text())
    t = data["classifier"]["template"]
    assert 0.04 <= t["mu_r"] <= 0.10 and 0 < t["sigma_r"] < 0.06
    assert data["calibration"]["source"] == "simulator:crowded_people_only"
    assert not [f for f in os.listdir(tmp_path) if f.startswith(".tmp-")]
    # loadable as the classifier's parameters
    lc.ClassifierParams.from_dict({"preset": "thesis", **data["classifier"]})
    with pytest.raises(SystemExit):
        cal.main(["--seeds", "1", "--scans-per-seed", "1", "--out",
                  os.path.join(cal.__file__.rsplit("/src/", 1)[0], "config", "leg_classifier.yaml")])


def test_calibration_from_a_labelled_bag(shared_data):
    path = os.path.join(shared_data, "real", "leg_tracker_training", "positive_2_extracted.bag")
    res = cal.radii_from_bag(path, "/training_scan", "/leg_cluster_positions", near=0.1)
    radii = cal.robust_radii(res["radii"])
    assert res["scans"] == 83 and radii.size > 50
    mu, _ = lc.template_parameters(radii)
    assert 0.03 < mu < 0.2  # real legs (trousers) in metres, not a wall
