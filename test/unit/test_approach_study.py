"""approach_study (thesis 6.3): LIKELY share vs distance, leg-group diagnostics, obstacle LIKELY rate."""
from __future__ import annotations

import pytest

from social_active_perception.evaluation import approach


def test_approach_preset_far_undefined_near_likely_under_006_noise():
    res = approach.leg_points("lab_group_vs_single", "approach", 0.06, [5.0, 1.0], scans=3, max_people=3)
    far, near = res[5.0], res[1.0]
    # at 5 m only the single person can be faced from inside the lab (the others: robot outside)
    assert far["people"] == 1 and near["people"] == 3
    assert far["likely"] == 0.0 and far["undefined"] > 1.0  # a 5 m leg shows < 8 beams: UNDEFINED
    assert near["likely_fraction"] > 0.8
    assert near["group_size"] > 8 and 1.0 <= near["groups_per_scan"] <= 2.0  # one group per leg
    assert near["radius_p50"] == pytest.approx(0.0666, abs=0.015)
    assert near["true_radius"] == pytest.approx(0.0666, abs=1e-12)


def test_adaptive_preset_fragments_near_legs_which_is_the_wrong_way_behaviour():
    res = approach.leg_points("lab_group_vs_single", "adaptive", 0.06, [5.0, 1.0], scans=3, max_people=3)
    near = res[1.0]
    # Under N(0, 0.06 m) noise the near legs fall apart into 2-3 point fragments with tiny radii.
    assert near["groups_per_scan"] > 4 and near["group_size"] < 4
    assert near["radius_p50"] < 0.03
    assert near["likely_fraction"] < res[5.0]["likely_fraction"]


def test_obstacle_likely_counts_add_up_and_approach_is_far_below_adaptive():
    a = approach.obstacle_likely("adaptive", 0.06, scans=1, step=1.0)
    b = approach.obstacle_likely("approach", 0.06, scans=1, step=1.0)
    for o in (a, b):
        assert o["scans"] > 10 and o["points"] > 300
        assert sum(o["likely_by_kind"].values()) == pytest.approx(o["likely"], abs=1e-9)
        assert o["likely_share"] == pytest.approx(o["likely"] / o["points"], rel=1e-9)
        assert set(o["likely_by_kind"]) == {"bin", "cone", "pole", "small_desk", "wall"}
    assert a["likely_by_kind"]["wall"] > 20 * max(b["likely_by_kind"]["wall"], 0.5)
    assert b["likely"] < 0.2 * a["likely"]


def test_main_rewrites_only_its_section(tmp_path):
    md = tmp_path / "RESULTS.md"
    md.write_text("# Results\n\n## Detection\n\nkept\n\n## Approach (thesis 6.3)\n\nold\n\n## Learning\n\nalso kept\n")
    rc = approach.main(["--distances", "4,1.5", "--noise", "0.06", "--presets", "thesis,approach", "--scans", "1",
                        "--max-people", "1", "--results-md", str(md)])
    assert rc == 0
    text = md.read_text()
    assert "kept" in text and "also kept" in text and "\nold\n" not in text
    section = text.split("## Approach (thesis 6.3)")[1].split("## Learning")[0]
    assert "| 0.06 | approach |" in section and "| 0.06 | thesis |" in section
    assert "lab_only_obstacles: LIKELY pts/scan" in section and "| bin | cone | pole | small_desk | wall |" in section
    with pytest.raises(SystemExit):
        approach.main(["--presets", "nope", "--results-md", ""])


def test_ablation_variants_change_one_thing_each():
    v = approach.variants()
    cal = v["adaptive+calibrated"]
    assert cal.grouping == v["adaptive"].grouping and cal.circle_fit == v["adaptive"].circle_fit
    assert (cal.template.mu_r, cal.template.sigma_r) != (0.0666, 0.0541)
    assert 0.04 < cal.template.mu_r < 0.10 and cal.template.likely_sigmas == 0.5
    ls = v["adaptive+least_squares"]
    assert ls.circle_fit == "least_squares" and ls.template == v["adaptive"].template
    assert v["approach+calibrated"].template.likely_min_points == 8
    with pytest.raises(ValueError, match="unknown preset"):
        approach.leg_points("lab_group_vs_single", "nope", 0.06, [1.0], scans=1)
