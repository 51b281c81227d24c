"""The gait's landing rules on a whole walk, end to end through the avatar.

On the project's own inverted-pendulum double loop (its measured ZMP is the
walker's footprints, which score 1.0), landing when the measured ZMP starts
its transfer keeps the avatar in step with the walker; landing at the plan's
t_c (which the projected r_i makes ~0) drifts out of phase as the walk goes
on. Measured with seed 0 over the whole 30 s: transfer rule 0.73, plan rule
0.53 (over the first 15 s only 0.73 against 0.68).

The planner's reachable areas grow in 16 levels (0.055 m of forward reach
each): with 8 (0.117 m each) r_f sat on the edge of a coarse area up to a
level's growth beyond where the walker steps, and seed 4 of the straight walk
settled into a mode with the avatar's feet 0.14 m ahead of the walker's
(contact stability 0.70; 0.95 with 16 levels).

In the loop's tight turns the capture point lies far from the walker's next
footprint (the walker keeps turning; the pendulum's capture assumes it
stops). A landing timed by the transfer moves onto the line the ZMP travels
along toward the walker's new foot (``GaitConfig.transfer_line_reach_m``),
and a step no reachable area admits may cross over the support foot as the
walker's does (``PlannerConfig.crossover_m``): seed 0 0.732 -> 0.827 with
the first, 0.933 with both.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import footfall.client.gait as gait_module
from footfall.client.avatar import AvatarConfig
from footfall.client.sources import load_recording
from footfall.evaluation.metrics import zmp_inside
from footfall.evaluation.reconstruct import reconstruct
from footfall.evaluation.reference import reference_zmp
from footfall.solver.polygons import polygons_overlap, sole_polygon

SPEC = "synthetic:figure8"


def _run(rule: str) -> dict[str, float]:
    frames = load_recording(SPEC, seed=0).frames()
    return reconstruct(frames, AvatarConfig(method="cps", landing_rule=rule)).metrics


def test_transfer_rule_keeps_the_avatar_in_step_with_the_walker():
    transfer = _run("transfer")
    plan = _run("plan")
    assert transfer["contact_stability"] >= plan["contact_stability"] + 0.15
    assert 0.9 <= transfer["step_count_ratio"] <= 1.1
    assert transfer["foot_skating_m"] == 0.0


def test_the_avatar_follows_the_walker_through_the_turns():
    metrics = _run("transfer")
    assert metrics["contact_stability"] >= 0.90  # 0.827 without the crossover, 0.732 neither
    assert metrics["landing_error_mean_m"] <= 0.06  # 0.068 without the crossover, 0.081
    assert 0.9 <= metrics["step_count_ratio"] <= 1.1


def test_straight_walk_does_not_settle_ahead_of_the_walker():
    frames = load_recording("synthetic:figure8?size=60&duration=20", seed=4).frames()
    metrics = reconstruct(frames, AvatarConfig(method="cps")).metrics
    assert metrics["contact_stability"] >= 0.93
    assert metrics["landing_error_mean_m"] <= 0.07
    assert 0.9 <= metrics["step_count_ratio"] <= 1.1


def test_height_variation_loop_keeps_the_zmp_covered():
    """The landing reads the transfer's direction once the transfer dominates the roll.

    At a 0.5 m/s transfer speed the ZMP's stance roll still bent the line the
    landing moves onto (``GaitConfig.transfer_speed_mps``): seed 2 scored
    0.916, 0.954 at 0.75 m/s.
    """
    frames = load_recording("synthetic:figure8-height", seed=2).frames()
    metrics = reconstruct(frames, AvatarConfig(method="cps")).metrics
    assert metrics["contact_stability"] >= 0.945  # 0.916 with a 0.5 m/s transfer speed
    assert 0.9 <= metrics["step_count_ratio"] <= 1.1


def test_avatar_rejects_an_unknown_landing_rule():
    with pytest.raises(ValueError, match="landing_rule"):
        AvatarConfig(landing_rule="whenever")


def test_the_quick_clearance_test_changes_no_step(monkeypatch):
    """Skipping the polygon test for soles apart on the stance axes moves no foot."""
    # never "apart" where the full separating-axis test finds an overlap
    rng = np.random.default_rng(7)
    for _ in range(3000):
        stance, stance_yaw = rng.uniform(-0.5, 0.5, 2), rng.uniform(-math.pi, math.pi)
        point, yaw = stance + rng.uniform(-0.35, 0.35, 2), stance_yaw + rng.normal(0.0, 0.4)
        if gait_module.separated_on_stance_axes(point, yaw, stance, stance_yaw, 0.25, 0.1, 0.01):
            assert not polygons_overlap(
                sole_polygon(point, yaw, 0.25, 0.1), sole_polygon(stance, stance_yaw, 0.25, 0.1),
                0.01,
            )
    frames = load_recording(SPEC, seed=0).frames()[:1500]

    def feet(states):
        return np.array([[foot.position for foot in state.feet] for state in states])

    quick = reconstruct(frames, AvatarConfig(method="cps"))
    monkeypatch.setattr(gait_module, "separated_on_stance_axes", lambda *args: False)
    full = reconstruct(frames, AvatarConfig(method="cps"))
    assert np.array_equal(feet(quick.states), feet(full.states))
    assert quick.metrics["steps"] == full.metrics["steps"] > 15


def _stop(monkeypatch, closing_stagger_m: float | None):
    """Straight walk, seed 0: metrics, uncovered ticks of the last 2.5 s, final stagger (m)."""
    if closing_stagger_m is not None:
        for_body = gait_module.GaitConfig.for_body
        monkeypatch.setattr(
            gait_module.GaitConfig, "for_body",
            classmethod(lambda cls, height, **kw: for_body(
                height, closing_stagger_m=closing_stagger_m, **kw
            )),
        )
    frames = load_recording("synthetic:figure8?size=60&duration=20", seed=0).frames()
    # the staggered last stance the closing step mends is the transfer rule's
    run = reconstruct(frames, AvatarConfig(method="cps", landing_rule="transfer"))
    trace = run.trace
    zmp = reference_zmp(trace.times, trace.waist_positions, trace.ground_z)
    last = trace.times > trace.times[-1] - 2.5
    polygons = [trace.support_polygons[index] for index in np.flatnonzero(last)]
    uncovered = int((~zmp_inside(zmp[last], polygons)).sum())
    feet = trace.feet_positions[-1, :, :2]
    yaw = float(trace.feet_yaw[-1, 0])
    stagger = abs(float((feet[0] - feet[1]) @ np.array([math.cos(yaw), math.sin(yaw)])))
    return run.metrics, uncovered, stagger


def test_a_walk_that_stops_closes_its_stance(monkeypatch):
    """The walker settles with its feet side by side; the avatar's last step joins them.

    Without the closing step the avatar stood in its last stride (the rear
    foot 0.26 m behind the front one) and the walker's CoM settled outside
    that staggered stance: 19 ticks of the last 2.5 s uncovered.
    """
    closed, closed_uncovered, closed_stagger = _stop(monkeypatch, None)
    assert closed_stagger < 0.05
    assert closed_uncovered <= 2
    assert 0.9 <= closed["step_count_ratio"] <= 1.1
    open_, open_uncovered, open_stagger = _stop(monkeypatch, 0.0)
    assert open_stagger > 0.2
    assert open_uncovered >= closed_uncovered + 10
    assert closed["contact_stability"] > open_["contact_stability"]
