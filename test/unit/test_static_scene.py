"""Static-scene suppression (perception/static_scene.py): ages, free-space clearing, rescoring."""
from __future__ import annotations

import numpy as np
import pytest

from social_active_perception.perception.static_scene import StaticScene, StaticSceneConfig


def test_a_pole_ages_and_a_walker_does_not():
    scene = StaticScene(StaticSceneConfig(resolution=0.1, min_age=2.0))
    pole = np.array([[3.05, 0.05]])
    ages = None
    for k in range(31):  # 3 s at 10 Hz, the walker moves 0.15 m per scan across the free space
        walker = np.array([[2.05, -1.5 + 0.15 * k]])
        ages = scene.update(np.vstack([pole, walker]), (0.0, 0.0), 0.1 * k)
    assert ages is not None
    assert ages[0] == pytest.approx(3.0)
    assert ages[1] == pytest.approx(0.0)
    share = scene.static_share([[3.05, 0.05], [2.05, 3.0]], np.vstack([pole, [[2.05, 3.0]]]), ages)
    np.testing.assert_allclose(share, [1.0, 0.0])
    np.testing.assert_allclose(scene.rescore([[3.05, 0.05], [2.05, 3.0]], [0.9, 0.8],
                                             np.vstack([pole, [[2.05, 3.0]]]), ages), [0.0, 0.8])


def test_a_cell_seen_free_starts_again():
    scene = StaticScene(StaticSceneConfig(resolution=0.1))
    for k in range(10):
        scene.update([[2.05, 0.05]], (0.0, 0.0), 0.1 * k)
    # the object left: a ray now passes through its cell to a wall behind it
    scene.update([[5.05, 0.05]], (0.0, 0.0), 1.0)
    ages = scene.update([[2.05, 0.05]], (0.0, 0.0), 1.1)
    assert ages[0] == pytest.approx(0.0)


def test_recentring_keeps_the_ages_of_the_scene():
    scene = StaticScene(StaticSceneConfig(resolution=0.1, size=20.0, max_free_range=2.0))
    target = np.array([[9.05, 0.05]])
    for k in range(40):  # the scanner drives 0.2 m per scan along x: re-centred at x > 5 m
        ages = scene.update(target, (0.2 * k, 0.0), 0.1 * k)
    assert scene.origin[0] > -10.0  # the grid moved
    assert ages[0] == pytest.approx(3.9)


def test_time_going_backwards_resets():
    scene = StaticScene()
    scene.update([[1.05, 0.05]], (0.0, 0.0), 5.0)
    ages = scene.update([[1.05, 0.05]], (0.0, 0.0), 6.0)
    assert ages[0] == pytest.approx(1.0)
    ages = scene.update([[1.05, 0.05]], (0.0, 0.0), 0.0)
    assert ages[0] == pytest.approx(0.0)


def test_bad_input_is_harmless():
    scene = StaticScene()
    assert scene.update(np.zeros((0, 2)), (0.0, 0.0), 0.0).shape == (0,)
    ages = scene.update([[np.nan, 1.0], [1e6, 0.0], [1.0, 1.0]], (0.0, 0.0), 0.1)
    assert ages.shape == (2,) and np.all(ages == 0.0)  # NaN dropped, far point outside the grid
    assert scene.static_share(np.zeros((0, 2)), [[1.0, 1.0]], [0.0]).shape == (0,)
    assert scene.static_share([[1.0, 1.0]], np.zeros((0, 2)), np.zeros(0)).tolist() == [0.0]
    with pytest.raises(ValueError):
        StaticScene(StaticSceneConfig(resolution=0.0))
