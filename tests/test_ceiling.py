"""The contact-stability ceiling of a step timing (footfall.evaluation.ceiling)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from footfall.evaluation.ceiling import contact_stability_ceiling, sole_coverage_ceiling, stances
from footfall.evaluation.reference import contact_stability
from footfall.solver.polygons import convex_hull

LENGTH, WIDTH = 0.25, 0.10


def _sole(centre: np.ndarray, yaw: float) -> np.ndarray:
    cosine, sine = math.cos(yaw), math.sin(yaw)
    half = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]]) * [0.5 * LENGTH, 0.5 * WIDTH]
    return half @ np.array([[cosine, sine], [-sine, cosine]]) + centre


def _exhaustive_cover(
    points: np.ndarray, yaw_step: float, length: float = LENGTH, width: float = WIDTH
) -> int:
    """Most points a closed sole covers, over yaws and the translations that matter."""
    best = 0
    for yaw in np.arange(0.0, math.pi, yaw_step):
        along = points @ [math.cos(yaw), math.sin(yaw)]
        across = points @ [-math.sin(yaw), math.cos(yaw)]
        for left in along:
            for bottom in across:
                inside = ((along >= left - 1e-12) & (along <= left + length)
                          & (across >= bottom - 1e-12) & (across <= bottom + width))
                best = max(best, int(inside.sum()))
    return best


def test_stances_are_the_runs_of_each_foot():
    contact = np.array([[1, 1], [1, 0], [1, 0], [1, 1], [0, 1], [1, 1]], dtype=bool)
    assert stances(contact) == [(0, 0, 4), (0, 5, 6), (1, 0, 1), (1, 3, 6)]
    assert stances(np.zeros((3, 2), dtype=bool)) == []
    with pytest.raises(ValueError, match=r"contact: expected shape \(T, 2\)"):
        stances(np.zeros((3, 3), dtype=bool))


def test_one_sole_covers_a_rotated_cluster_and_not_two_far_apart():
    rng = np.random.default_rng(3)
    local = rng.uniform([-0.11, -0.04], [0.11, 0.04], size=(40, 2))
    yaw = 0.7
    rotation = np.array([[math.cos(yaw), math.sin(yaw)], [-math.sin(yaw), math.cos(yaw)]])
    cluster = local @ rotation + [1.0, -2.0]
    assert sole_coverage_ceiling(cluster, LENGTH, WIDTH) == 40
    far = np.vstack([cluster[:15], cluster[15:] + [0.6, 0.0]])
    assert sole_coverage_ceiling(far, LENGTH, WIDTH) == 25
    assert sole_coverage_ceiling(np.full((3, 2), np.nan), LENGTH, WIDTH) == 0
    assert sole_coverage_ceiling(np.zeros((1, 2)), LENGTH, WIDTH) == 1


@pytest.mark.parametrize("seed", range(8))
def test_the_sole_bound_lies_between_the_sole_and_its_slack(seed):
    rng = np.random.default_rng(seed)
    points = rng.normal(size=(int(rng.integers(2, 25)), 2)) * rng.uniform(0.03, 0.3)
    bound = sole_coverage_ceiling(points, LENGTH, WIDTH)
    # never below what a sole covers at any yaw (searched finer than the bound's 3 degrees)
    assert _exhaustive_cover(points, math.radians(1.0)) <= bound
    # never above what a sole enlarged by the bound's slack covers at the searched yaws:
    # the yaw margin on each side and up to two 5 mm cells
    step = math.radians(3.0)
    slack = 2.0 * (0.5 * math.hypot(LENGTH, WIDTH) * 0.5 * step) + 2.0 * 0.005 + 1e-9
    assert bound <= _exhaustive_cover(points, step, LENGTH + slack, WIDTH + slack)


def _timeline():
    """Walk-like contact: double support, single support on each foot in turn."""
    pattern = [(1, 1)] * 10 + [(1, 0)] * 30 + [(1, 1)] * 10 + [(0, 1)] * 30 + [(1, 1)] * 10
    return np.array(pattern, dtype=bool)


@pytest.mark.parametrize("seed", range(6))
def test_no_placement_scores_above_the_ceiling(seed):
    rng = np.random.default_rng(seed)
    contact = _timeline()
    zmp = np.cumsum(rng.normal(scale=0.03, size=(len(contact), 2)), axis=0)
    ceiling = contact_stability_ceiling(zmp, contact, LENGTH, WIDTH)
    for _ in range(30):
        poses = {stance: (zmp[stance[1]] + rng.normal(scale=0.1, size=2), rng.uniform(0, math.pi))
                 for stance in stances(contact)}
        polygons = []
        for tick in range(len(contact)):
            corners = [_sole(*poses[stance]) for stance in poses
                       if stance[1] <= tick < stance[2]]
            polygons.append(convex_hull(np.vstack(corners)))
        assert contact_stability(zmp, polygons) <= ceiling + 1e-12


def test_a_zmp_that_jumps_beyond_a_sole_in_single_support_caps_the_ceiling():
    contact = _timeline()
    zmp = np.zeros((len(contact), 2))
    zmp[25:40] = [0.5, 0.0]  # half of the left foot's single support is 0.5 m away
    assert contact_stability_ceiling(zmp, contact, LENGTH, WIDTH) == pytest.approx(
        (len(contact) - 15) / len(contact)
    )
    # a ZMP the soles can follow: a placement at the ceiling exists
    still = np.zeros((len(contact), 2))
    assert contact_stability_ceiling(still, contact, LENGTH, WIDTH) == 1.0


def test_the_ceiling_counts_valid_ticks_and_never_covers_a_flight_or_nan():
    contact = _timeline()
    contact[40:45] = False  # no foot down
    zmp = np.zeros((len(contact), 2))
    zmp[60] = np.nan
    total = len(contact)
    assert contact_stability_ceiling(zmp, contact, LENGTH, WIDTH) == pytest.approx(
        (total - 6) / total
    )
    valid = np.ones(total, dtype=bool)
    valid[40:45] = False
    assert contact_stability_ceiling(zmp, contact, LENGTH, WIDTH, valid) == pytest.approx(
        (total - 6) / (total - 5)
    )
    assert math.isnan(contact_stability_ceiling(zmp, contact, LENGTH, WIDTH, np.zeros(total, bool)))


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        ((np.zeros((4, 3)), np.ones((4, 2), bool), LENGTH, WIDTH), "zmp, contact: expected"),
        ((np.zeros((4, 2)), np.ones((5, 2), bool), LENGTH, WIDTH), "zmp, contact: expected"),
        ((np.zeros((4, 2)), np.ones((4, 2), bool), 0.0, WIDTH), "sole: expected a positive"),
        ((np.zeros((4, 2)), np.ones((4, 2), bool), LENGTH, WIDTH, np.ones(3, bool)),
         r"valid: expected shape \(4,\)"),
    ],
)
def test_bad_input_is_refused(arguments, message):
    contact = arguments[1].copy()
    contact[:, 1] = False  # single support, so the sole is used
    with pytest.raises(ValueError, match=message):
        contact_stability_ceiling(arguments[0], contact, *arguments[2:])


@pytest.mark.parametrize("seed", range(4))
def test_blocks_count_like_one_table(monkeypatch, seed):
    import footfall.evaluation.ceiling as ceiling

    rng = np.random.default_rng(seed)
    points = rng.normal(size=(60, 2)) * 0.4
    whole = sole_coverage_ceiling(points, LENGTH, WIDTH)
    monkeypatch.setattr(ceiling, "_DENSE_CELLS", 16)  # every yaw goes through the blocks
    assert sole_coverage_ceiling(points, LENGTH, WIDTH) == whole


def test_a_zmp_far_off_costs_neither_memory_nor_coverage():
    # where the waist's vertical acceleration nears -g the ZMP flies off by kilometres:
    # one summed-area table over that extent would take terabytes
    rng = np.random.default_rng(5)
    cluster = rng.uniform([-0.1, -0.04], [0.1, 0.04], size=(30, 2))
    outliers = np.array([[3.0e3, -2.0e3], [-1.0e4, 4.0e4], [3.0e3, -2.0e3 + 0.01]])
    assert sole_coverage_ceiling(np.vstack([cluster, outliers]), LENGTH, WIDTH) == 30
