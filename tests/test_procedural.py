"""The ``procedural`` baseline: VR-toolkit stepping through the same gait and body."""

from __future__ import annotations

import math

import numpy as np
import pytest

from footfall.client.avatar import Avatar, AvatarConfig
from footfall.client.gait import Gait, GaitConfig
from footfall.client.sources import open_source
from footfall.solver.polygons import convex_hull, sole_polygon
from footfall.solver.procedural import (
    ProceduralConfig,
    ProceduralPlanner,
    distance_outside,
    predicted_ground_point,
)
from footfall.solver.step_plan import PlannerInput

SOLE = sole_polygon(np.zeros(2), 0.0, 0.25, 0.10)
BOTH = convex_hull(np.vstack([sole_polygon(np.array([0.0, y]), 0.0, 0.25, 0.10)
                              for y in (0.08, -0.08)]))


def planner_input(com=(0.0, 0.0, 0.9), velocity=(0.0, 0.0, 0.0), polygon=SOLE,
                  heading=0.0, support_yaw=0.0, swing_side=1) -> PlannerInput:
    return PlannerInput(
        com_position=np.array(com, dtype=float),
        com_velocity=np.array(velocity, dtype=float),
        zmp=np.array(com[:2], dtype=float),
        support_polygon=polygon,
        support_centre=np.zeros(3),
        heading=heading,
        swing_side=swing_side,
        support_yaw=support_yaw,
    )


def test_standing_over_the_support_takes_no_step():
    plan = ProceduralPlanner().plan(planner_input(polygon=BOTH))
    assert plan.status == "captured" and math.isinf(plan.duration_s)


def test_a_ground_point_beyond_the_threshold_steps_where_the_velocity_predicts():
    config = ProceduralConfig()
    plan = ProceduralPlanner(config).plan(planner_input(com=(0.1, 0.0, 0.9),
                                                        velocity=(0.5, 0.0, 0.0)))
    predicted = 0.1 + 0.5 * config.prediction_s
    assert plan.status == "feasible"
    assert plan.landing == pytest.approx([predicted, config.foot_offset_m, 0.0])
    assert plan.duration_s == pytest.approx(1.0 / config.step_rate_hz)


def test_the_landing_goes_to_the_swing_foots_side_and_the_heading_frame():
    config = ProceduralConfig()
    plan = ProceduralPlanner(config).plan(planner_input(
        com=(0.0, 0.4, 0.9), heading=math.pi / 2, support_yaw=math.pi / 2, swing_side=-1))
    # heading +y: the left axis is -x; a right swing lands on +x of the ground point
    assert plan.landing[:2] == pytest.approx([config.foot_offset_m, 0.4])


def test_a_turn_past_the_angle_steps_even_over_the_support():
    config = ProceduralConfig()
    turned = planner_input(polygon=BOTH, heading=config.angle_threshold_rad + 0.05)
    assert ProceduralPlanner(config).plan(turned).status == "feasible"
    within = planner_input(polygon=BOTH, heading=config.angle_threshold_rad - 0.05)
    assert ProceduralPlanner(config).plan(within).status == "captured"


def test_a_faster_body_steps_quicker():
    slow = ProceduralPlanner().plan(planner_input(com=(0.5, 0, 0.9), velocity=(0.8, 0, 0)))
    fast = ProceduralPlanner().plan(planner_input(com=(0.5, 0, 0.9), velocity=(2.0, 0, 0)))
    assert fast.duration_s == pytest.approx(slow.duration_s / 2.0)


def test_the_prediction_is_clamped_and_distances_measured_to_the_polygon():
    point = predicted_ground_point(np.zeros(3), np.array([3.0, 4.0, 0.0]), 1.0, 0.5)
    assert point == pytest.approx([0.3, 0.4])
    assert distance_outside(SOLE, np.array([0.0, 0.0])) == 0.0
    assert distance_outside(SOLE, np.array([0.125 + 0.2, 0.0])) == pytest.approx(0.2)
    assert math.isinf(distance_outside(np.zeros((0, 2)), np.zeros(2)))


def test_config_scales_lengths_with_height_and_refuses_bad_values():
    tall = ProceduralConfig.for_body(2.1)
    assert tall.step_threshold_m == pytest.approx(ProceduralConfig().step_threshold_m * 1.2)
    assert tall.step_rate_hz == ProceduralConfig().step_rate_hz
    with pytest.raises(ValueError, match=r"^step_rate_hz: expected a finite value > 0, got 0.0$"):
        ProceduralConfig(step_rate_hz=0.0)
    with pytest.raises(ValueError, match=r"^height_m: expected a body height in \(0.5, 2.5\) m"):
        ProceduralConfig.for_body(3.0)
    with pytest.raises(ValueError, match="finite CoM state"):
        ProceduralPlanner().plan(planner_input(com=(math.nan, 0.0, 0.9)))


def test_fixed_duration_steps_keep_the_landing_time_of_their_lift_off():
    """``retime_swing=False``: later plans move the landing point, never its time."""
    gait = Gait(GaitConfig(landing_rule="plan", retime_swing=False), ProceduralPlanner())
    times, landings = [], []
    velocity = np.array([0.6, 0.0, 0.0])
    for tick in range(120):
        t = tick * 0.01
        com = np.array([0.6 * t, 0.0, 0.9])
        state = gait.update(t, com, velocity, com[:2], 0.0)
        if state.phase == "swing":
            times.append(state.landing_time_s)
            landings.append(state.plan.landing[:2].copy())
    assert times, "the walker never stepped"
    first_swing = [time for time in times if time == times[0]]
    assert len(first_swing) > 5 and len(set(first_swing)) == 1
    assert not np.allclose(landings[0], landings[len(first_swing) - 1])


def frames(spec: str):
    source = open_source(spec)
    try:
        return list(source.frames())
    finally:
        source.close()


def test_the_procedural_avatar_walks_with_a_walker_and_stands_with_a_stander():
    walker = Avatar(AvatarConfig(method="procedural"))
    walking = [walker.step(frame) for frame in frames("synthetic:figure8?duration=6")]
    assert walking[-1].metrics["steps"] >= 3
    assert all(state.method == "procedural" for state in walking)
    avatar = Avatar(AvatarConfig(method="procedural"))
    standing = [avatar.step(frame) for frame in frames("synthetic:standing?duration=6")]
    assert standing[-1].metrics["steps"] == 0
    assert avatar.gait_config.landing_rule == "plan" and not avatar.gait_config.retime_swing
