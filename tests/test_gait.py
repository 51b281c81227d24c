from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from footfall.client.gait import LEFT, RIGHT, ComState, Gait, GaitConfig, hermite, wrap_angle
from footfall.solver.polygons import contains, sole_polygon
from footfall.solver.step_plan import PlannerInput, StepPlan

DT = 0.01


class FakePlanner:
    """Test double of footfall.solver.planner.Planner: answers from a rule, records inputs."""

    def __init__(self, rule: Callable[[PlannerInput], tuple[str, np.ndarray, float]]) -> None:
        self.rule = rule
        self.inputs: list[PlannerInput] = []
        self.now = 0.0

    def plan(self, planner_input: PlannerInput) -> StepPlan:
        self.inputs.append(planner_input)
        status, landing, duration = self.rule(planner_input)
        return StepPlan(
            status=status,
            landing=np.asarray(landing, dtype=float),
            duration_s=float(duration),
            alpha=0.5,
            omega_i=3.0,
            region_index=-1 if status == "captured" else 0,
            zmp_initial=np.asarray(planner_input.zmp, dtype=float),
        )


def captured(_: PlannerInput) -> tuple[str, np.ndarray, float]:
    return "captured", np.zeros(3), 0.0


def step_ahead(length: float = 0.3, duration: float = 0.4, clock: FakePlanner | None = None):
    """Always step: the swing foot lands `length` ahead of the stance foot, beside it.

    With a clock, the contact switch is `duration` after the first plan from
    each support (the time left shrinks tick by tick, as with a real planner);
    without, every plan says `duration` from now.
    """
    switch: dict[tuple[float, ...], float] = {}

    def rule(planner_input: PlannerInput) -> tuple[str, np.ndarray, float]:
        forward = np.array([math.cos(planner_input.heading), math.sin(planner_input.heading), 0])
        left = np.array([-forward[1], forward[0], 0.0])
        landing = (
            planner_input.support_centre
            + length * forward
            + planner_input.swing_side * 0.2 * left
        )
        if clock is None:
            return "feasible", landing, duration
        polygon = planner_input.support_polygon
        area = 0.5 * abs(float(np.sum(polygon[:, 0] * np.roll(polygon[:, 1], -1)
                                      - np.roll(polygon[:, 0], -1) * polygon[:, 1])))
        key = (*np.round(planner_input.support_centre[:2], 9), round(area, 9))
        switch.setdefault(key, clock.now + duration)
        return "feasible", landing, max(switch[key] - clock.now, 0.0)

    return rule


def stepper(length: float = 0.3, duration: float = 0.4) -> FakePlanner:
    planner = FakePlanner(captured)
    planner.rule = step_ahead(length, duration, clock=planner)
    return planner


def run(gait: Gait, ticks: int, com=None, zmp=None, heading=0.0, start=0.0, velocity=None):
    """Run the gait; ``zmp="stance"`` puts the ZMP on the foot that landed last."""
    states = []
    on_stance = np.array([0.0, -0.08])
    for tick in range(ticks):
        time_s = start + tick * DT
        position = np.array([0.0, 0.0, 0.9]) if com is None else com(time_s)
        if isinstance(zmp, str):
            if states and states[-1].landed:
                on_stance = states[-1].feet[states[-1].stance_foot].position[:2].copy()
            point = on_stance
        else:
            point = position[:2] if zmp is None else zmp(time_s)
        yaw = heading(time_s) if callable(heading) else heading
        if isinstance(gait.planner, FakePlanner):
            gait.planner.now = time_s
        speed = np.zeros(3) if velocity is None else np.asarray(velocity, dtype=float)
        states.append(gait.update(time_s, position, speed, point, yaw))
    return states


def test_stands_still_while_captured():
    gait = Gait(GaitConfig(), FakePlanner(captured))
    states = run(gait, 300)
    first = states[0]
    assert np.allclose(first.feet[LEFT].position, [0.0, 0.08, 0.0])
    assert np.allclose(first.feet[RIGHT].position, [0.0, -0.08, 0.0])
    for state in states:
        assert state.phase == "standing"
        assert state.steps == 0
        assert all(foot.in_contact for foot in state.feet)
        assert np.array_equal(state.feet[LEFT].position, first.feet[LEFT].position)
    # hull of two 0.25 x 0.10 soles 0.16 m apart: 0.25 x 0.26
    hull = states[-1].support_polygon
    assert np.allclose(np.ptp(hull, axis=0), [0.25, 0.26])


@pytest.mark.parametrize(
    ("com_y", "velocity_y", "zmp_y"),
    [
        (-0.06, 0.0, -0.08),  # weight shifted onto the right foot, quasi-statically
        (0.0, -0.3, 0.05),  # moving onto the right foot, the ZMP pushing off the left one
    ],
)
def test_first_step_lifts_the_foot_farthest_from_where_the_weight_heads(com_y, velocity_y, zmp_y):
    """Before a first step the CoM moves onto the stance foot, the ZMP toward the other."""
    planner = FakePlanner(step_ahead())
    gait = Gait(GaitConfig(), planner)
    gait.update(0.0, np.array([0.0, 0.0, 0.9]), np.zeros(3), np.zeros(2), 0.0)  # feet placed
    for tick in range(1, 100):
        state = gait.update(
            tick * DT, np.array([0.0, com_y, 0.9]), np.array([0.0, velocity_y, 0.0]),
            np.array([0.0, zmp_y]), 0.0,
        )
        if state.phase != "standing":
            break
    assert state.phase == "swing"
    assert state.swing_foot == LEFT
    assert not state.feet[LEFT].in_contact and state.feet[RIGHT].in_contact
    last = planner.inputs[-1]
    assert last.swing_side == 1
    assert np.allclose(last.support_centre, [0.0, -0.08, 0.0])
    assert np.allclose(state.support_polygon, sole_polygon(np.array([0.0, -0.08]), 0.0, 0.25, 0.1))


@pytest.mark.parametrize(("rule", "lifted"), [("rhythm", RIGHT), ("transfer", LEFT)])
def test_with_the_rhythm_rule_the_first_step_lifts_the_foot_the_com_sways_away_from(rule, lifted):
    """D30: the CoM moves sideways onto the stance foot (here the left), the ZMP on the right.

    A walk under way when the avatar starts, or a gait's initiation: the sway
    names the stance foot as after a heel strike (D17); the transfer rule reads
    no sway and keeps the foot farthest from where the weight heads (D24).
    """
    planner = FakePlanner(step_ahead())
    gait = Gait(GaitConfig(landing_rule=rule), planner)
    gait.update(0.0, np.array([0.0, 0.0, 0.9]), np.zeros(3), np.zeros(2), 0.0)  # feet placed
    for tick in range(1, 100):
        state = gait.update(
            tick * DT, np.array([0.01 * tick, 0.0, 0.9]), np.array([1.0, 0.1, 0.0]),
            np.array([0.01 * tick, -0.1]), 0.0,
        )
        if state.phase != "standing":
            break
    assert state.phase == "swing"
    assert state.swing_foot == lifted


def test_lands_exactly_on_the_plan_at_the_planned_time():
    gait = Gait(GaitConfig(), stepper(0.3, 0.45))
    states = run(gait, 100, zmp=lambda t: np.array([0.0, -0.1]))
    landing = next(k for k, state in enumerate(states) if state.landed)
    assert landing == 45
    foot = states[landing].feet[LEFT]
    assert foot.in_contact
    assert np.allclose(foot.position, [0.3, 0.12, 0.0], atol=1e-12)
    assert np.allclose(states[landing - 1].feet[LEFT].position[:2], [0.3, 0.12], atol=0.02)
    assert states[landing].phase == "double_support"
    assert all(f.in_contact for f in states[landing].feet)


def test_feet_alternate_with_double_support_between_steps():
    config = GaitConfig()
    gait = Gait(config, stepper(0.3, 0.4))
    states = run(gait, 400, zmp="stance")
    swings = [s.swing_foot for s in states if s.phase == "swing"]
    order = [swings[0]] + [b for a, b in zip(swings, swings[1:], strict=False) if a != b]
    assert order[:6] == [LEFT, RIGHT, LEFT, RIGHT, LEFT, RIGHT]
    landings = [k for k, s in enumerate(states) if s.landed]
    assert len(landings) >= 6
    for k in landings[:-1]:
        double = 0
        while states[k + double].phase == "double_support":
            assert all(f.in_contact for f in states[k + double].feet)
            double += 1
        # swing of 0.4 s and 20 % of a step in double support: 0.1 s
        assert double == round(0.4 * 0.2 / 0.8 / DT)


def test_double_support_waits_for_the_weight_on_the_new_stance_foot():
    config = GaitConfig(double_support_max_s=0.3)
    gait = Gait(config, stepper(0.3, 0.4))
    # the ZMP stays on the old stance (right) foot: the left foot, just landed,
    # does not carry the weight, so the right foot lifts only when forced
    states = run(gait, 120, zmp=lambda t: np.array([0.0, -0.1]))
    landing = next(k for k, s in enumerate(states) if s.landed)
    lift = next(k for k in range(landing, 120) if states[k].phase == "swing")
    assert lift - landing == round(config.double_support_max_s / DT)
    assert states[lift].swing_foot == RIGHT


def test_a_step_from_standing_waits_for_the_weight_on_the_stance_foot():
    config = GaitConfig(double_support_max_s=0.2)
    gait = Gait(config, stepper(0.3, 0.4))
    # ZMP between the feet, in neither sole: the swing starts after the bounded wait
    states = run(gait, 40, zmp=lambda t: np.array([0.0, 0.0]))
    lift = next(k for k, s in enumerate(states) if s.phase == "swing")
    assert lift == round(config.double_support_max_s / DT)
    gait = Gait(config, stepper(0.3, 0.4))
    states = run(gait, 40, zmp=lambda t: np.array([0.0, 0.0]) if t < 0.05 else np.array([0, 0.07]))
    lift = next(k for k, s in enumerate(states) if s.phase == "swing")
    assert lift == 5
    assert states[lift].swing_foot == RIGHT


def test_a_step_from_standing_waits_out_the_step_delay():
    config = GaitConfig(step_delay_s=0.12)
    gait = Gait(config, stepper(0.3, 0.4))
    states = run(gait, 40, zmp=lambda t: np.array([0.0, -0.08]))
    lift = next(k for k, s in enumerate(states) if s.phase == "swing")
    assert lift == 12


ON_RIGHT = np.array([0.0, -0.08])
"""A ZMP on the right sole of the initial stance: a step from standing may start at once."""
AHEAD = np.array([0.2, 0.0, 0.9])
"""A waist 0.2 m ahead of the initial soles' centres."""


def waist_only_steps(planner_input: PlannerInput) -> tuple[str, np.ndarray, float]:
    """Not captured for a CoM ahead of the soles (x > 0.1 m), captured otherwise."""
    if planner_input.com_position[0] > 0.1:
        return step_ahead()(planner_input)
    return "captured", np.zeros(3), 0.0


def standing_gait(config: GaitConfig, rule) -> Gait:
    """A gait whose feet were placed under a CoM at the origin (first tick at t = -DT)."""
    gait = Gait(config, FakePlanner(rule))
    gait.update(-DT, np.array([0.0, 0.0, 0.9]), np.zeros(3), ON_RIGHT, 0.0)
    return gait


def test_a_capturable_second_com_keeps_the_avatar_standing():
    # the waist is past the soles, the upper body's CoM (x = 0) is over them
    over_the_feet = ComState(np.array([0.0, 0.0, 0.9]), np.zeros(3), np.zeros(2))
    gait = standing_gait(GaitConfig(), waist_only_steps)
    for tick in range(100):
        state = gait.update(tick * DT, AHEAD, np.zeros(3), ON_RIGHT, 0.0, over_the_feet)
        assert state.phase == "standing" and state.steps == 0
    assert isinstance(gait.planner, FakePlanner)
    assert any(p.com_position[0] == 0.0 for p in gait.planner.inputs)  # it was asked
    # without it the same waist steps at once
    gait = standing_gait(GaitConfig(), waist_only_steps)
    assert gait.update(0.0, AHEAD, np.zeros(3), ON_RIGHT, 0.0).phase == "swing"
    # and so it does when the second CoM is past the soles too
    gait = standing_gait(GaitConfig(), waist_only_steps)
    beyond = ComState(np.array([0.15, 0.0, 0.9]), np.zeros(3), np.zeros(2))
    assert gait.update(0.0, AHEAD, np.zeros(3), ON_RIGHT, 0.0, beyond).phase == "swing"


def test_the_whole_body_com_keeps_a_folding_body_standing():
    # a bend: the waist goes back past the soles, the upper body forward past them,
    # and the whole body's CoM, legs on the soles, stays over them
    back, forward = np.array([-0.3, 0.0, 0.0]), np.array([0.3, 0.0, 0.0])
    upper = ComState(np.array([0.15, 0.0, 0.9]), forward, np.zeros(2))
    whole = ComState(np.array([0.0, 0.0, 0.9]), np.zeros(3), np.zeros(2))
    gait = standing_gait(GaitConfig(), waist_only_steps)
    for tick in range(100):
        state = gait.update(tick * DT, AHEAD, back, ON_RIGHT, 0.0, upper, whole)
        assert state.phase == "standing" and state.steps == 0
    # without the whole body's CoM the same fold steps at once
    gait = standing_gait(GaitConfig(), waist_only_steps)
    assert gait.update(0.0, AHEAD, back, ON_RIGHT, 0.0, upper).phase == "swing"
    # and a body that does not fold (a walk start: both move forward) steps even with it
    gait = standing_gait(GaitConfig(), waist_only_steps)
    assert gait.update(0.0, AHEAD, forward, ON_RIGHT, 0.0, upper, whole).phase == "swing"
    bad = ComState(np.zeros(3), np.zeros(3), np.zeros(3))
    message = r"^whole_body_com.zmp: expected shape \(2,\), got \(3,\)$"
    with pytest.raises(ValueError, match=message):
        gait.update(1.0, AHEAD, back, ON_RIGHT, 0.0, upper, bad)


def test_update_rejects_a_bad_second_com():
    gait = Gait(GaitConfig(), FakePlanner(captured))
    bad = ComState(np.zeros(2), np.zeros(3), np.zeros(2))
    with pytest.raises(ValueError, match=r"^body_com.position: expected shape \(3,\), got \(2,\)$"):
        gait.update(0.0, np.zeros(3), np.zeros(3), np.zeros(2), 0.0, bad)
    bad = ComState(np.zeros(3), np.array([0.0, math.nan, 0.0]), np.zeros(2))
    with pytest.raises(ValueError, match=r"^body_com.velocity: expected finite values"):
        gait.update(0.0, np.zeros(3), np.zeros(3), np.zeros(2), 0.0, bad)


def test_captured_over_the_new_stance_foot_means_standing_still():
    def rule(planner_input: PlannerInput):
        if planner_input.support_centre[0] > 0.2:  # the left foot, after its step
            return "captured", np.zeros(3), 0.0
        return "feasible", np.array([0.3, 0.1, 0.0]), 0.4

    gait = Gait(GaitConfig(), FakePlanner(rule))
    states = run(gait, 200, zmp="stance")
    assert states[-1].phase == "standing"
    assert states[-1].steps == 1
    assert all(f.in_contact for f in states[-1].feet)


def test_swing_passes_the_mid_swing_waypoint_beside_the_support_foot():
    config = GaitConfig()
    gait = Gait(config, stepper(0.4, 0.5))
    states = run(gait, 50, zmp=lambda t: np.array([0.0, -0.1]))
    middle = states[25]
    assert middle.phase == "swing"
    assert middle.feet[LEFT].position[2] == pytest.approx(config.swing_height_m, abs=1e-9)
    # sideways away from the right (support) foot by at least 0.15 m
    assert middle.feet[LEFT].position[1] - (-0.08) >= config.swing_lateral_m - 1e-9
    heights = [s.feet[LEFT].position[2] for s in states]
    assert max(heights) <= config.swing_height_m + 0.02
    steps = np.diff([s.feet[LEFT].position for s in states], axis=0)
    assert np.max(np.linalg.norm(steps, axis=1)) < 0.05  # no jumps: < 5 m/s
    assert np.allclose(states[0].foot_velocities[LEFT], 0.0)


def test_retargeting_keeps_the_swing_continuous_and_lands_on_the_new_point():
    def rule(planner_input: PlannerInput):
        if len(planner_input.support_polygon) == 4 and rule.calls > 20:
            landing = np.array([0.5, 0.3, 0.0])
        else:
            landing = np.array([0.3, 0.1, 0.0])
        rule.calls += 1
        return "feasible", landing, 0.5 - 0.01 * rule.calls

    rule.calls = 0
    gait = Gait(GaitConfig(), FakePlanner(rule))
    states = run(gait, 80, zmp=lambda t: np.array([0.0, -0.1]))
    landing = next(k for k, s in enumerate(states) if s.landed)
    assert np.allclose(states[landing].feet[LEFT].position, [0.5, 0.3, 0.0])
    path = np.array([s.feet[LEFT].position for s in states[: landing + 1]])
    assert np.max(np.linalg.norm(np.diff(path, axis=0), axis=1)) < 0.06
    assert np.min(path[:, 2]) >= 0.0  # never below the ground


def test_a_late_retarget_never_takes_the_sole_below_the_ground():
    def rule(planner_input: PlannerInput):
        rule.calls += 1
        late = rule.calls > 35  # just before landing, the target jumps back and sideways
        landing = np.array([-0.2, 0.3, 0.0]) if late else np.array([0.4, 0.1, 0.0])
        return "feasible", landing, max(0.4 - 0.01 * rule.calls, 0.0)

    rule.calls = 0
    gait = Gait(GaitConfig(), FakePlanner(rule))
    states = run(gait, 60, zmp=lambda t: np.array([0.0, -0.08]))
    heights = [s.feet[LEFT].position[2] for s in states]
    assert min(heights) >= 0.0
    landing = next(k for k, s in enumerate(states) if s.landed)
    assert np.allclose(states[landing].feet[LEFT].position, [-0.2, 0.3, 0.0])


@pytest.mark.parametrize(("duration", "expected_ticks"), [(10.0, 80), (0.45, 80), (0.0, 30)])
def test_landing_time_stays_within_the_bounds_fixed_at_lift_off(duration, expected_ticks):
    gait = Gait(GaitConfig(step_min_s=0.3, step_max_s=0.8), FakePlanner(step_ahead(0.3, duration)))
    states = run(gait, 120, zmp=lambda t: np.array([0.0, -0.1]))
    landing = next(k for k, s in enumerate(states) if s.landed)
    assert landing == expected_ticks


def test_a_captured_plan_in_flight_keeps_the_last_landing_point():
    def rule(planner_input: PlannerInput):
        rule.calls += 1
        if rule.calls > 10:
            return "captured", np.zeros(3), 0.0
        return "feasible", np.array([0.3, 0.1, 0.0]), 0.4

    rule.calls = 0
    gait = Gait(GaitConfig(), FakePlanner(rule))
    states = run(gait, 100, zmp=lambda t: np.array([0.0, -0.1]))
    landing = next(k for k, s in enumerate(states) if s.landed)
    assert np.allclose(states[landing].feet[LEFT].position, [0.3, 0.1, 0.0])
    assert states[-1].phase == "standing"
    assert states[-1].steps == 1


def test_swinging_foot_turns_to_the_heading_and_stance_foot_keeps_its_yaw():
    gait = Gait(GaitConfig(), stepper(0.3, 0.4))
    states = run(gait, 120, zmp=lambda t: np.array([0.0, -0.1]), heading=lambda t: 0.5 * t)
    for previous, state in zip(states, states[1:], strict=False):
        for index in (LEFT, RIGHT):
            if previous.feet[index].in_contact and state.feet[index].in_contact:
                assert state.feet[index].yaw == previous.feet[index].yaw
                assert np.array_equal(state.feet[index].position, previous.feet[index].position)
        if state.landed:
            foot = next(f for f, p in zip(state.feet, previous.feet, strict=True)
                        if not p.in_contact)
            assert foot.yaw == pytest.approx(0.5 * state.time_s)


def test_support_polygon_is_the_hull_of_the_soles_in_contact():
    gait = Gait(GaitConfig(), stepper(0.3, 0.4))
    for state in run(gait, 150, zmp=lambda t: np.array([0.0, -0.1])):
        for foot in state.feet:
            corners = sole_polygon(foot.position[:2], foot.yaw, 0.25, 0.10)
            inside = contains(state.support_polygon, 0.999 * corners + 0.001 * foot.position[:2])
            assert bool(np.all(inside)) == foot.in_contact


@settings(max_examples=50, derandomize=True, deadline=None)
@given(
    st.lists(st.floats(-2.0, 2.0), min_size=12, max_size=12),
    st.floats(0.05, 2.0),
)
def test_hermite_meets_its_end_conditions(values, duration):
    p0, v0, p1, v1 = (np.array(values[k : k + 3]) for k in range(0, 12, 3))
    start, start_velocity = hermite(1.0, p0, v0, 1.0 + duration, p1, v1, 1.0)
    end, end_velocity = hermite(1.0, p0, v0, 1.0 + duration, p1, v1, 1.0 + duration)
    assert np.allclose(start, p0) and np.allclose(start_velocity, v0)
    assert np.allclose(end, p1) and np.allclose(end_velocity, v1)
    # the velocity is the derivative of the position
    middle = 1.0 + 0.37 * duration
    step = 1e-6
    before, _ = hermite(1.0, p0, v0, 1.0 + duration, p1, v1, middle - step)
    after, _ = hermite(1.0, p0, v0, 1.0 + duration, p1, v1, middle + step)
    _, velocity = hermite(1.0, p0, v0, 1.0 + duration, p1, v1, middle)
    assert np.allclose((after - before) / (2 * step), velocity, atol=1e-4)


def test_wrap_angle():
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_angle(-0.25) == pytest.approx(-0.25)


def test_for_body_scales_lengths_with_height():
    config = GaitConfig.for_body(1.5)
    assert config.sole_length_m == pytest.approx(0.25 * 1.5 / 1.75)
    assert config.transfer_line_reach_m == pytest.approx(0.125 * 1.5 / 1.75)
    assert config.closing_stagger_m == pytest.approx(0.10 * 1.5 / 1.75)
    assert config.closing_walk_steps == 3
    assert config.step_min_s == 0.3
    assert GaitConfig.for_body(1.5, step_max_s=0.7).step_max_s == 0.7


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (
            {"step_min_s": 0.5, "step_max_s": 0.4},
            "step_max_s: expected >= step_min_s (0.5), got 0.4",
        ),
        ({"sole_length_m": 0.0}, "sole_length_m: expected a finite value > 0, got 0.0"),
        ({"double_support_fraction": 1.0},
         "double_support_fraction: expected a value in [0, 1), got 1.0"),
    ],
)
def test_config_validation_messages(kwargs, message):
    with pytest.raises(ValueError) as error:
        GaitConfig(**kwargs)
    assert str(error.value) == message


def test_update_rejects_bad_input():
    gait = Gait(GaitConfig(), FakePlanner(captured))
    with pytest.raises(ValueError, match=r"^zmp: expected finite values, got \[nan, 0.0\]$"):
        gait.update(0.0, np.zeros(3), np.zeros(3), np.array([math.nan, 0.0]), 0.0)
    with pytest.raises(ValueError, match=r"^com_position: expected shape \(3,\), got \(2,\)$"):
        gait.update(0.0, np.zeros(2), np.zeros(3), np.zeros(2), 0.0)
    gait.update(1.0, np.zeros(3), np.zeros(3), np.zeros(2), 0.0)
    with pytest.raises(ValueError, match=r"^time_s: expected a time after the previous tick"):
        gait.update(1.0, np.zeros(3), np.zeros(3), np.zeros(2), 0.0)


WALKING = np.array([1.0, 0.0, 0.0])
"""A CoM velocity above ``GaitConfig.walking_speed_mps``: the transfer rule applies."""


def transfer_at(start_s: float, speed_mps: float = 3.0):
    """A ZMP resting on the right sole until ``start_s``, then crossing to the left at speed."""

    def zmp(time_s: float) -> np.ndarray:
        moved = max(time_s - start_s, 0.0) * speed_mps
        return np.array([0.0, -0.1]) + moved * np.array([0.6, 0.8])

    return zmp


def test_walking_swing_waits_above_its_landing_point_for_the_weight_transfer():
    config = GaitConfig(transfer_line_reach_m=0.0)  # the landing point as planned
    gait = Gait(config, stepper(0.3, 0.45))
    states = run(gait, 100, zmp=transfer_at(0.65), velocity=WALKING)
    landing = next(k for k, state in enumerate(states) if state.landed)
    # lift-off at tick 0; the plan says 0.45 s, the weight leaves the right sole at 0.65 s:
    # the speed filter (15 ms) crosses 0.5 m/s within two ticks of the start of the transfer
    assert 66 <= landing <= 67
    waiting = states[50]
    assert waiting.phase == "swing"
    assert np.allclose(waiting.feet[LEFT].position, [0.3, 0.12, config.hover_height_m])
    assert np.allclose(waiting.foot_velocities[LEFT], 0.0)
    assert np.allclose(states[landing].feet[LEFT].position, [0.3, 0.12, 0.0], atol=1e-12)
    path = np.array([s.feet[LEFT].position for s in states[: landing + 1]])
    assert np.max(np.linalg.norm(np.diff(path, axis=0), axis=1)) < 0.05  # no jumps


def transfer_toward(point, start_s: float = 0.65, speed_mps: float = 3.0):
    """A ZMP resting on the right sole (0, -0.1) until ``start_s``, then heading for ``point``."""
    origin = np.array([0.0, -0.1])
    direction = (np.asarray(point, dtype=float) - origin) / np.linalg.norm(point - origin)

    def zmp(time_s: float) -> np.ndarray:
        return origin + max(time_s - start_s, 0.0) * speed_mps * direction

    return zmp, origin, direction


def test_a_walking_landing_moves_onto_the_line_the_zmp_travels_along():
    # planned landing (0.3, 0.12); the weight heads for a foot 5 cm to its left
    planned = np.array([0.3, 0.12])
    zmp, origin, direction = transfer_toward(planned + [0.0, 0.05])
    states = run(Gait(GaitConfig(), stepper(0.3, 0.45)), 100, zmp=zmp, velocity=WALKING)
    landing = next(k for k, state in enumerate(states) if state.landed)
    nearest = origin + float((planned - origin) @ direction) * direction
    assert np.linalg.norm(nearest - planned) == pytest.approx(0.05 * 0.3 / np.hypot(0.3, 0.27))
    assert np.allclose(states[landing].feet[LEFT].position, [*nearest, 0.0], atol=1e-9)
    # the foot stays where it landed
    assert np.allclose(states[landing + 5].feet[LEFT].position, [*nearest, 0.0], atol=1e-12)


@pytest.mark.parametrize(
    "config, offset",
    [
        (GaitConfig(), [0.0, 0.30]),  # the line passes 0.15 m away: noise, the plan stands
        (GaitConfig(transfer_line_reach_m=0.0), [0.0, 0.05]),  # turned off
        # the plan rule lands at t_c (0.45 s) with the ZMP already on its way: not moved
        (GaitConfig(landing_rule="plan"), [0.0, 0.05]),
    ],
)
def test_a_landing_far_from_the_zmp_line_or_not_timed_by_it_stays_as_planned(config, offset):
    planned = np.array([0.3, 0.12])
    zmp, _, _ = transfer_toward(planned + offset, start_s=0.35)
    states = run(Gait(config, stepper(0.3, 0.45)), 100, zmp=zmp, velocity=WALKING)
    landing = next(k for k, state in enumerate(states) if state.landed)
    assert np.allclose(states[landing].feet[LEFT].position, [*planned, 0.0], atol=1e-12)


def on_the_stance_sole(planner_input: PlannerInput) -> tuple[str, np.ndarray, float]:
    """Always step, to a point 0.1 m ahead of the stance sole's centre: on that sole."""
    forward = np.array([math.cos(planner_input.heading), math.sin(planner_input.heading), 0.0])
    return "feasible", planner_input.support_centre + 0.1 * forward, 0.4


@pytest.mark.parametrize("rule", ["plan", "transfer"])
def test_a_landing_on_the_stance_sole_moves_sideways_until_it_clears_it(rule):
    config = GaitConfig(landing_rule=rule)
    gait = Gait(config, FakePlanner(on_the_stance_sole))
    states = run(gait, 100, zmp=transfer_at(0.65), velocity=WALKING)
    landing = next(k for k, state in enumerate(states) if state.landed)
    left, right = states[landing].feet[LEFT], states[landing].feet[RIGHT]
    assert states[landing].stance_foot == LEFT  # the left foot swung from beside the right
    # same yaw: the soles clear each other once 0.10 m (width) + 0.01 m apart sideways
    offset = left.position[:2] - right.position[:2]
    assert config.sole_width_m + config.sole_clearance_m <= offset[1]
    if rule == "plan":  # the least move (the transfer rule then moves it onto the ZMP's line)
        assert offset[0] == pytest.approx(0.1, abs=1e-12)
        assert offset[1] <= config.sole_width_m + config.sole_clearance_m + 1e-3
    # and the swing never hovered over the other sole either
    for state in states[: landing + 1]:
        assert state.feet[LEFT].position[1] - state.feet[RIGHT].position[1] >= 0.1


def test_walking_swing_lands_at_the_latest_bound_without_a_transfer():
    config = GaitConfig(step_max_s=0.7)
    gait = Gait(config, stepper(0.3, 0.45))
    states = run(gait, 100, zmp=lambda t: np.array([0.0, -0.1]), velocity=WALKING)
    landing = next(k for k, state in enumerate(states) if state.landed)
    assert landing == 70


def test_walking_swing_never_lands_before_the_shortest_step():
    config = GaitConfig(step_min_s=0.3)
    gait = Gait(config, stepper(0.3, 0.45))
    states = run(gait, 100, zmp=transfer_at(0.1), velocity=WALKING)
    landing = next(k for k, state in enumerate(states) if state.landed)
    assert landing == 30


def test_plan_rule_keeps_the_planned_landing_time_while_walking():
    gait = Gait(GaitConfig(landing_rule="plan"), stepper(0.3, 0.45))
    states = run(gait, 100, zmp=transfer_at(0.65), velocity=WALKING)
    assert next(k for k, state in enumerate(states) if state.landed) == 45


def test_a_slow_com_keeps_the_planned_landing_time():
    # no walking rhythm to lock to below walking_speed_mps: the plan's time holds
    gait = Gait(GaitConfig(walking_speed_mps=0.3), stepper(0.3, 0.45))
    states = run(gait, 100, zmp=transfer_at(0.65), velocity=[0.2, 0.0, 0.0])
    assert next(k for k, state in enumerate(states) if state.landed) == 45


def test_zmp_speed_is_low_passed_with_its_time_constant():
    config = GaitConfig(zmp_speed_time_constant_s=0.015)
    gait = Gait(config, FakePlanner(captured))
    run(gait, 40, zmp=lambda t: np.array([2.0 * t, 0.0]))
    assert gait.zmp_speed == pytest.approx(2.0, rel=1e-6)
    gait = Gait(config, FakePlanner(captured))
    run(gait, 2, zmp=lambda t: np.array([2.0 * t, 0.0]))
    assert gait.zmp_speed == pytest.approx(2.0 * (1.0 - np.exp(-DT / 0.015)), rel=1e-9)


def test_walking_double_support_ends_when_the_zmp_settles_nearer_the_new_foot():
    config = GaitConfig(double_support_max_s=0.4)

    def zmp(time_s: float) -> np.ndarray:
        # transfer at 0.65 s toward the landed left foot (0.3, 0.12), stopping 0.1 m short
        # of it, outside its sole: nearer the new foot than the old one
        start, end = np.array([0.0, -0.1]), np.array([0.3, 0.02])
        share = min(max((time_s - 0.65) / 0.1, 0.0), 1.0)
        return start + share * (end - start)

    gait = Gait(config, stepper(0.3, 0.45))
    states = run(gait, 140, zmp=zmp, velocity=WALKING)
    landing = next(k for k, state in enumerate(states) if state.landed)
    lift = next(k for k in range(landing, 140) if states[k].phase == "swing")
    assert lift - landing < round(config.double_support_max_s / DT)
    assert states[lift].swing_foot == RIGHT
    plan_rule = Gait(GaitConfig(double_support_max_s=0.4, landing_rule="plan"), stepper(0.3, 0.45))
    states = run(plan_rule, 140, zmp=zmp, velocity=WALKING)
    landing = next(k for k, state in enumerate(states) if state.landed)
    lift = next(k for k in range(landing, 140) if states[k].phase == "swing")
    assert lift - landing == round(config.double_support_max_s / DT)


@pytest.mark.parametrize(
    "field, value",
    [("landing_rule", "sometimes"), ("transfer_speed_mps", 0.0), ("hover_height_m", -0.01),
     ("zmp_speed_time_constant_s", float("nan")), ("walking_speed_mps", -1.0),
     ("transfer_line_reach_m", -0.1), ("transfer_line_reach_m", float("inf")),
     ("sole_clearance_m", -0.01)],
)
def test_transfer_rule_settings_are_validated(field, value):
    with pytest.raises(ValueError, match=field):
        GaitConfig(**{field: value})


def walk_then_stop(stop_x: float = 0.8, length: float = 0.3):
    """Steps of ``length`` along x while walking; captured once the stance foot is past ``stop_x``.

    A negative ``length`` walks backwards (the heading stays +x), stopping
    once the stance foot is past ``-stop_x``.
    """
    forward = step_ahead(length, 0.45)

    def rule(planner_input: PlannerInput) -> tuple[str, np.ndarray, float]:
        if math.copysign(1.0, length) * planner_input.support_centre[0] > stop_x:
            return "captured", np.zeros(3), 0.0
        return forward(planner_input)

    return rule


def landings(states):
    return [(k, state.stance_foot, state.feet[state.stance_foot].position.copy())
            for k, state in enumerate(states) if state.landed]


def test_a_walk_that_stops_closes_its_stance_beside_the_front_foot():
    config = GaitConfig(closing_walk_steps=3)
    gait = Gait(config, FakePlanner(walk_then_stop()))
    states = run(gait, 400, zmp="stance", velocity=WALKING)
    steps = landings(states)
    # three walking steps of 0.3 m (x = 0.3, 0.6, 0.9), then the rear foot closes beside
    assert [round(float(p[0]), 6) for _, _, p in steps[:3]] == [0.3, 0.6, 0.9]
    assert len(steps) == 4
    closing_tick, closing_foot, closing_at = steps[3]
    front = states[-1].feet[1 - closing_foot].position
    assert closing_foot == RIGHT
    assert np.allclose(closing_at, front + np.array([0.0, -config.stance_width_m, 0.0]))
    lift = max(k for k in range(closing_tick) if states[k].phase != "swing") + 1
    # lands at the shortest step without waiting for a weight transfer that never comes
    assert (closing_tick - lift) * DT == pytest.approx(config.step_min_s, abs=DT)
    assert states[-1].phase == "standing"
    assert all(foot.in_contact for foot in states[-1].feet)


def test_a_walk_backwards_that_stops_closes_its_stance_too():
    config = GaitConfig(closing_walk_steps=3)
    gait = Gait(config, FakePlanner(walk_then_stop(length=-0.3)))
    states = run(gait, 400, zmp="stance", velocity=-WALKING)
    steps = landings(states)
    assert [round(float(p[0]), 6) for _, _, p in steps[:3]] == [-0.3, -0.6, -0.9]
    assert len(steps) == 4
    _, closing_foot, closing_at = steps[3]
    front = states[-1].feet[1 - closing_foot].position
    assert np.allclose(closing_at, front + np.array([0.0, -config.stance_width_m, 0.0]))


@pytest.mark.parametrize(
    "config",
    [GaitConfig(closing_stagger_m=0.0), GaitConfig(closing_walk_steps=4),
     GaitConfig(closing_stagger_m=0.35)],
    ids=["off", "walk too short", "stance not staggered enough"],
)
def test_no_closing_step_when_off_after_a_short_walk_or_a_small_stagger(config):
    gait = Gait(config, FakePlanner(walk_then_stop()))
    states = run(gait, 400, zmp="stance", velocity=WALKING)
    assert len(landings(states)) == 3
    assert states[-1].phase == "standing"


def test_a_pause_longer_than_a_double_support_starts_a_new_walk_count():
    """Two steps, a standstill, one more step: three landings, but not one walk."""
    config = GaitConfig(closing_walk_steps=3)
    paused = {"until": math.inf}
    forward = step_ahead(0.3, 0.45)
    planner = FakePlanner(captured)

    def rule(planner_input: PlannerInput) -> tuple[str, np.ndarray, float]:
        x = planner_input.support_centre[0]
        both = len(planner_input.support_polygon) > 4
        if x > 0.8:
            return "captured", np.zeros(3), 0.0
        if x > 0.5 and planner.now < paused["until"]:
            if both and not math.isfinite(paused["until"]):
                paused["until"] = planner.now + 2.0  # stand 2 s over both feet
            return "captured", np.zeros(3), 0.0
        return forward(planner_input)

    planner.rule = rule
    gait = Gait(config, planner)
    states = run(gait, 600, zmp="stance", velocity=WALKING)
    assert any(state.phase == "standing" for state in states[150:300])
    assert len(landings(states)) == 3  # the third landing counts as a walk's first


@pytest.mark.parametrize(
    ("field", "value"),
    [("closing_stagger_m", -0.1), ("closing_stagger_m", math.nan), ("closing_walk_steps", 0),
     ("closing_walk_steps", 2.5), ("closing_walk_steps", True)],
)
def test_closing_step_settings_are_validated(field, value):
    with pytest.raises(ValueError, match=field):
        GaitConfig(**{field: value})


def test_a_bend_held_still_keeps_the_body_standing():
    """Folded by position, not motion: the waist behind, the upper body ahead, both still.

    ``cmu02_06_bend_scoop_iclone`` stepped at 1.2 s, holding a scoop with the
    pelvis 0.18 m behind its heels: no velocity said it was folding.
    """
    def off_the_soles_steps(planner_input: PlannerInput) -> tuple[str, np.ndarray, float]:
        """Not captured for a CoM more than 0.1 m before or behind the soles' centre."""
        if abs(planner_input.com_position[0]) > 0.1:
            return step_ahead()(planner_input)
        return captured(planner_input)

    behind = np.array([-0.3, 0.0, 0.6])
    upper = ComState(np.array([0.2, 0.0, 0.7]), np.zeros(3), np.zeros(2))
    whole = ComState(np.array([0.0, 0.0, 0.6]), np.zeros(3), np.zeros(2))
    gait = standing_gait(GaitConfig(), off_the_soles_steps)
    for tick in range(100):
        state = gait.update(tick * DT, behind, np.zeros(3), ON_RIGHT, 0.0, upper, whole)
        assert state.phase == "standing" and state.steps == 0
    # a lean held still, waist and upper body on the same side, still steps
    leaning = ComState(np.array([-0.4, 0.0, 0.7]), np.zeros(3), np.zeros(2))
    gait = standing_gait(GaitConfig(), off_the_soles_steps)
    assert gait.update(0.0, behind, np.zeros(3), ON_RIGHT, 0.0, leaning, whole).phase == "swing"


@pytest.mark.parametrize(("steps_to_capture", "postponed"), [(1, True), (2, False)])
def test_a_two_step_plans_duration_only_hastens_the_landing(steps_to_capture, postponed):
    """The first of two steps to capture has no t_c: its duration is the fallback's guess."""

    class Planner:
        def __init__(self) -> None:
            self.calls = 0

        def plan(self, planner_input: PlannerInput) -> StepPlan:
            polygon = planner_input.support_polygon
            one_sole = float(np.ptp(polygon[:, 1])) < 0.15  # not the hull of both
            self.calls += one_sole
            landing = planner_input.support_centre + np.array([0.3, 0.2, 0.0])
            later = self.calls > 1  # after the lift-off every plan asks for more time
            return StepPlan(
                status="feasible", landing=landing, duration_s=0.45 if later else 0.35,
                alpha=0.9, omega_i=3.0, region_index=0,
                zmp_initial=np.asarray(planner_input.zmp, dtype=float),
                steps_to_capture=1 if not later else steps_to_capture,
            )

    gait = Gait(GaitConfig(), Planner())
    states = run(gait, 100, zmp=lambda t: np.array([0.0, -0.08]))
    landing = next(k for k, state in enumerate(states) if state.landed)
    assert (landing > 40) is postponed, landing


def test_the_trailing_sole_of_a_walking_double_support_pushes_off_on_its_ball():
    config = GaitConfig(double_support_max_s=0.4)

    def zmp(time_s: float) -> np.ndarray:  # the weight moves onto the landed left foot
        start, end = np.array([0.0, -0.1]), np.array([0.3, 0.02])
        return start + min(max((time_s - 0.65) / 0.1, 0.0), 1.0) * (end - start)

    states = run(Gait(config, stepper(0.3, 0.45)), 140, zmp=zmp, velocity=WALKING)
    landing = next(k for k, state in enumerate(states) if state.landed)
    lift = next(k for k in range(landing, 140) if states[k].phase == "swing")
    rolls = np.array([[foot.roll_rad for foot in state.feet] for state in states])
    assert np.all(rolls[:landing] == 0.0)  # nothing pushes off before a walking landing
    assert np.all(rolls[landing:lift, LEFT] == 0.0)  # the landed foot is flat
    trailing = rolls[landing:lift, RIGHT]
    assert np.all(np.diff(trailing) >= 0.0) and trailing[-1] > 0.0
    assert trailing[-1] <= config.push_off_rad + 1e-12
    # on its ball, the trailing sole supports with its front only: the hull lost the heel
    behind = states[lift - 1].feet[RIGHT].position[0] - 0.5 * config.sole_length_m
    assert states[lift - 1].support_polygon[:, 0].min() > behind + 0.1 * config.sole_length_m
    # lifted, the heel comes back flat within the release time
    release = round(config.push_off_release_s / DT) + 1
    assert rolls[lift + release, RIGHT] == 0.0
    assert np.all(np.diff(rolls[lift - 1 : lift + release + 1, RIGHT]) <= 0.0)


def test_no_push_off_when_switched_off_or_outside_a_walk():
    def zmp(time_s: float) -> np.ndarray:
        start, end = np.array([0.0, -0.1]), np.array([0.3, 0.02])
        return start + min(max((time_s - 0.65) / 0.1, 0.0), 1.0) * (end - start)

    off = run(Gait(GaitConfig(push_off_rad=0.0), stepper(0.3, 0.45)), 140, zmp=zmp,
              velocity=WALKING)
    slow = run(Gait(GaitConfig(), stepper(0.3, 0.45)), 140, zmp=zmp)  # no walking speed
    for states in (off, slow):
        assert all(foot.roll_rad == 0.0 for state in states for foot in state.feet)


@pytest.mark.parametrize("field", ["push_off_rad", "push_off_release_s"])
def test_push_off_settings_are_validated(field):
    with pytest.raises(ValueError, match=field):
        GaitConfig(**{field: -0.1})
