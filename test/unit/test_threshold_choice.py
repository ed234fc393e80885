"""The tune-set threshold rule (perception/dr_spaam/threshold_choice.py)."""
from __future__ import annotations

import numpy as np

from social_active_perception.perception.dr_spaam import threshold_choice as tc
from social_active_perception.perception.dr_spaam.evaluation import Scored


def _rows(f1s):
    return {t: {"precision": 0.0, "recall": 0.0, "f1": f} for t, f in f1s.items()}


def test_choose_takes_the_best_mean_f1_among_thresholds_within_the_clutter_bound():
    real = _rows({0.3: 0.2, 0.5: 0.4, 0.7: 0.5})
    sim = _rows({0.3: 0.9, 0.5: 0.8, 0.7: 0.6})
    ok = {"cone": 0.0, "table_leg": 0.0, "bin": 0.0}
    assert tc.choose(real, sim, {0.3: ok, 0.5: ok, 0.7: ok}) == 0.5  # means 0.55, 0.60, 0.55
    bad = dict(ok, cone=0.06)
    assert tc.choose(real, sim, {0.3: ok, 0.5: bad, 0.7: ok}) == 0.3  # 0.5 breaks the bound; tie -> lower
    assert tc.choose(real, sim, {0.3: dict(ok, pole=0.9), 0.5: bad, 0.7: bad}) == 0.3  # poles are not a goal class
    assert tc.choose(real, sim, {0.3: bad, 0.5: bad, 0.7: bad}) is None


def test_clutter_shares_and_f1_rows_count_exactly():
    shares = tc.clutter_shares({"cone": [0.0, 0.4, 0.8, 0.9], "bin": []}, thresholds=(0.3, 0.85))
    assert shares == {0.3: {"cone": 0.75}, 0.85: {"cone": 0.25}}
    sc = Scored([np.array([[1.0, 0.0], [3.0, 0.0]])], [np.array([0.9, 0.4])], [np.array([[1.1, 0.0]])])
    rows = tc.f1_rows(sc, thresholds=(0.3, 0.5))
    assert rows[0.3]["precision"] == 0.5 and rows[0.3]["recall"] == 1.0
    assert rows[0.5]["precision"] == 1.0 and rows[0.5]["f1"] == 1.0


def test_table_marks_the_chosen_row():
    real = _rows({0.3: 0.2, 0.5: 0.4})
    lines = tc.table(real, real, {0.3: {"cone": 0.1}, 0.5: {"cone": 0.0}}, {0.3: 2.0, 0.5: 1.0}, 0.5)
    assert lines[0].count("|") == lines[1].count("|") == lines[2].count("|") == 7
    assert lines[3].startswith("| **0.50**") and not lines[2].startswith("| **")
