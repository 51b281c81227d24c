from __future__ import annotations

import math

import numpy as np
import pytest
from motions import trunk_bend

from footfall.client.avatar import Avatar, AvatarConfig
from footfall.client.body import kinematics as kinematics_module
from footfall.client.body import rotations as rotations_module
from footfall.client.sources import open_source
from footfall.client.tracking import PELVIS, TrackingFrame
from footfall.state import METHODS, AvatarState


def frames(spec: str) -> list[TrackingFrame]:
    source = open_source(spec)
    try:
        return list(source.frames())
    finally:
        source.close()


@pytest.fixture(scope="module")
def walk() -> list[TrackingFrame]:
    return frames("synthetic:figure8?duration=6")


def run(avatar: Avatar, sequence: list[TrackingFrame]) -> list[AvatarState]:
    return [avatar.step(frame) for frame in sequence]


@pytest.mark.parametrize("method", METHODS)
def test_a_tick_fills_every_field_of_the_avatar_state(walk, method):
    """Shapes and bookkeeping; the body's upper-body error is reported, not hidden."""
    avatar = Avatar(AvatarConfig(user="ada", method=method, height_m=1.75, mass_kg=55.0))
    states = run(avatar, walk[:150])
    skeleton = avatar.skeleton
    segments, joints = len(skeleton.segment_names), len(skeleton.joint_names)
    assert segments > 10 and joints > 40
    assert skeleton.height_m == 1.75
    for index, state in enumerate(states):
        assert state.user == "ada" and state.method == method
        assert state.session_id == avatar.session_id
        assert state.sequence == index
        assert state.tracking_time_s == walk[index].time_s
        assert state.segment_positions.shape == (segments, 3)
        assert state.segment_orientations.shape == (segments, 4)
        assert state.joint_angles.shape == (joints,)
        assert np.array_equal(state.com_tracked, walk[index].positions[PELVIS])
        assert state.zmp.shape == (3,) and np.all(np.isfinite(state.zmp))
        assert state.support_polygon.ndim == 2 and state.support_polygon.shape[1] == 2
        assert state.plan.status in ("feasible", "fallback", "captured")
        assert math.isfinite(state.send_time_s)
        assert set(state.metrics) >= {"steps", "contact_stability", "upper_body_error_max_m"}
    errors = [state.metrics["upper_body_error_max_m"] for state in states]
    assert all(math.isfinite(error) and error >= 0.0 for error in errors)
    assert avatar.last_pose is not None
    assert avatar.last_pose.upper_body_error_max_m == errors[-1]


def test_walking_takes_steps_and_standing_does_not(walk):
    walking = run(Avatar(AvatarConfig()), walk)
    assert walking[-1].metrics["steps"] >= 3
    travelled = np.linalg.norm(walking[-1].feet[0].position[:2] - walking[0].feet[0].position[:2])
    assert travelled > 0.5  # the operator walks 0.9 m; the feet follow
    for foot in walking[-1].feet:
        assert np.linalg.norm(foot.position[:2] - walking[-1].com_tracked[:2]) < 0.3
    assert any(not foot.in_contact for state in walking for foot in state.feet)
    standing = run(Avatar(AvatarConfig()), frames("synthetic:standing?duration=6"))
    assert standing[-1].metrics["steps"] == 0
    assert all(foot.in_contact for state in standing for foot in state.feet)


def test_feet_in_contact_stay_put_and_on_the_ground(walk):
    states = run(Avatar(AvatarConfig()), walk)
    for previous, state in zip(states, states[1:], strict=False):
        for before, after in zip(previous.feet, state.feet, strict=True):
            assert after.position[2] >= -1e-9
            if before.in_contact and after.in_contact:
                assert np.array_equal(before.position, after.position)


def test_the_avatar_is_causal(walk):
    """A tick depends only on the frames seen so far."""
    full = run(Avatar(AvatarConfig()), walk[:300])
    cut = run(Avatar(AvatarConfig()), walk[:200])
    for a, b in zip(full[:200], cut, strict=True):
        assert np.array_equal(a.feet[0].position, b.feet[0].position)
        assert np.array_equal(a.zmp, b.zmp)


def test_untracked_waist_is_held_and_time_going_back_is_repaired(walk):
    avatar = Avatar(AvatarConfig())
    first = avatar.step(walk[0])
    blank = walk[1].positions.copy()
    blank[PELVIS] = np.nan
    second = avatar.step(TrackingFrame(walk[1].time_s, blank, walk[1].orientations,
                                       walk[1].truth, walk[1].flags))
    assert np.array_equal(second.com_tracked, first.com_tracked)
    third = avatar.step(walk[1])  # the same timestamp again
    assert third.tracking_time_s > second.tracking_time_s
    fresh = Avatar(AvatarConfig())
    with pytest.raises(ValueError, match=r"^frame: expected a tracked pelvis \(waist\) position"):
        fresh.step(TrackingFrame(0.0, blank, walk[0].orientations, walk[0].truth))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"method": "walk"},
         "method: expected one of cps, cps-fixed, capture-point, procedural, got 'walk'"),
        ({"height_m": 3.0}, "height_m: expected a human height in (0.5, 2.5) m, got 3.0"),
        ({"mass_kg": -1.0}, "mass_kg: expected a finite value > 0, got -1.0"),
        ({"user": ""}, "user: expected a non-empty name, got ''"),
        (
            {"colour": (2.0, 0.0, 0.0)},
            "colour: expected three values in [0, 1], got (2.0, 0.0, 0.0)",
        ),
        (
            {"standing_com": "body"},
            "standing_com: expected one of upper-body, waist, got 'body'",
        ),
    ],
)
def test_config_validation(kwargs, message):
    with pytest.raises(ValueError) as error:
        AvatarConfig(**kwargs)
    assert str(error.value) == message


def test_a_trunk_bend_over_planted_feet_makes_no_step():
    bend = trunk_bend()
    still = Avatar(AvatarConfig())
    states = run(still, bend)
    assert states[-1].metrics["steps"] == 0
    # the waist left the soles, the upper body's CoM did not
    middle = 300
    polygon = states[middle].support_polygon
    assert np.min(polygon[:, 0]) > states[middle].com_tracked[0]
    assert still.config.standing_com == "upper-body"
    # the paper's waist-only test steps on the same motion
    waist_only = Avatar(AvatarConfig(standing_com="waist"))
    assert run(waist_only, bend)[-1].metrics["steps"] >= 2


def test_the_live_inside_test_matches_the_array_expression():
    # footfall.client.avatar._inside (plain floats, every tick) against the array form it replaced
    from footfall.client.avatar import _inside
    from footfall.solver.polygons import convex_hull

    rng = np.random.default_rng(11)
    for _ in range(300):
        polygon = convex_hull(rng.uniform(-0.3, 0.3, (int(rng.integers(3, 9)), 2)))
        points = np.vstack([rng.uniform(-0.35, 0.35, (6, 2)), polygon[:1],
                            0.5 * (polygon[0] + polygon[1]), [[np.nan, 0.0]]])
        edges = np.roll(polygon, -1, axis=0) - polygon
        for point in points:
            relative = point - polygon
            expected = bool(np.all(edges[:, 0] * relative[:, 1] - edges[:, 1] * relative[:, 0]
                                   > 0.0))
            assert _inside(polygon, point) is expected


@pytest.mark.skipif(
    not kinematics_module.KINEMATICS_COMPILED, reason="client/body/_kinematics.c is not built"
)
@pytest.mark.parametrize("method", METHODS)
def test_the_avatar_moves_the_same_on_the_numpy_kinematics(monkeypatch, walk, method):
    # the compiled forward kinematics and segment quaternions against their numpy twins
    sequence = walk
    compiled = run(Avatar(AvatarConfig(method=method)), sequence)
    monkeypatch.setattr(kinematics_module, "_kernel", None)
    monkeypatch.setattr(rotations_module, "_kernel", None)
    twin = run(Avatar(AvatarConfig(method=method)), sequence)
    assert len(compiled) == len(twin) == len(sequence) >= 600
    assert compiled[-1].metrics["steps"] >= 3  # a walk, not a stand
    for tick, (got, expected) in enumerate(zip(compiled, twin, strict=True)):
        for name in ("joint_angles", "segment_positions", "segment_orientations", "com_body",
                     "root_position", "root_orientation", "zmp"):
            np.testing.assert_allclose(getattr(got, name), getattr(expected, name), rtol=0.0,
                                       atol=1e-9, err_msg=f"{name} at tick {tick}")
        for foot, twin_foot in zip(got.feet, expected.feet, strict=True):
            np.testing.assert_allclose(foot.position, twin_foot.position, rtol=0.0, atol=1e-9)
            assert foot.in_contact == twin_foot.in_contact
        assert got.plan.status == expected.plan.status
        assert got.metrics["steps"] == expected.metrics["steps"]
        assert got.metrics["upper_body_error_max_m"] == pytest.approx(
            expected.metrics["upper_body_error_max_m"], abs=1e-9
        )


def test_the_step_alpha_floor_follows_the_landing_rule():
    from footfall.client.avatar import TRANSFER_STEP_ALPHA_MIN
    from footfall.solver.planner import PlannerConfig

    transfer = Avatar(AvatarConfig(landing_rule="transfer"))
    assert transfer.planner_config.step_alpha_min == TRANSFER_STEP_ALPHA_MIN == 0.85
    # at the planner's t_c the α search times the step: the SPEC's whole range
    plan = Avatar(AvatarConfig(landing_rule="plan"))
    assert plan.planner_config.step_alpha_min == PlannerConfig().step_alpha_min == 0.5
    # and a walk's feasible steps keep to it
    frames = list(open_source("figure8").frames())[:1000]
    alphas = []
    for frame in frames:
        state = transfer.step(frame)
        if state.plan.status == "feasible":
            alphas.append(state.plan.alpha)
    assert alphas and min(alphas) >= 0.85


def test_the_gait_gets_the_whole_body_com_of_the_last_pose(monkeypatch):
    avatar = Avatar(AvatarConfig())
    passed = []
    update = avatar.gait.update

    def recording_update(*args, **kwargs):
        passed.append(args[6] if len(args) > 6 else kwargs.get("whole_body_com"))
        return update(*args, **kwargs)

    monkeypatch.setattr(avatar.gait, "update", recording_update)
    poses = []
    for frame in trunk_bend()[:300]:
        avatar.step(frame)
        assert avatar.last_pose is not None
        poses.append(avatar.last_pose.com.copy())
    assert passed[0] is None  # no pose before the first tick
    for whole, previous in zip(passed[50:], poses[49:-1], strict=True):
        assert whole is not None
        assert np.allclose(whole.position, previous, atol=5e-3)  # filtered, one tick old
    # the paper's waist-only test passes neither CoM
    waist_only = Avatar(AvatarConfig(standing_com="waist"))
    for frame in trunk_bend()[:5]:
        waist_only.step(frame)
    assert waist_only._whole_body_com is None and waist_only._body_com is None


def test_a_recorded_scoop_over_planted_feet_takes_few_steps(shared_data):
    """``cmu02_06_bend_scoop``: the operator folds at the hips twice and steps once.

    The pelvis goes back as the trunk goes forward, so neither the waist nor
    the upper body's CoM stays capturable over the soles; the whole body's,
    legs on the soles, does. Without it the avatar took 10 steps (8-12 over
    body heights 1.65-1.85 m); with it 2 (2-3).
    """
    from footfall.client.sources import load_recording
    from footfall.evaluation.reconstruct import reconstruct

    clip = shared_data / "mocap" / "cmu02_06_bend_scoop_iclone.csv"
    recording = load_recording(str(clip))
    metrics = reconstruct(recording.frames(), AvatarConfig()).metrics
    assert metrics["truth_steps"] == 1
    assert metrics["steps"] <= 3


def test_the_live_metrics_count_fallback_and_two_step_ticks_apart(walk):
    """``two_step_fraction``: the ticks whose plan is the first of two steps to capture."""
    avatar = Avatar(AvatarConfig(method="cps"))
    fallback = two_steps = 0
    for frame in walk:
        state = avatar.step(frame)
        plan = avatar.last_gait.plan if avatar.last_gait is not None else None
        if plan is not None:
            fallback += plan.status == "fallback"
            two_steps += plan.status == "feasible" and plan.steps_to_capture == 2
    ticks = len(walk)
    assert two_steps > 0
    assert state.metrics["two_step_fraction"] == pytest.approx(two_steps / ticks)
    assert state.metrics["infeasible_fraction"] == pytest.approx(fallback / ticks)


@pytest.mark.parametrize("height_m", [1.55, 1.75, 1.95])
def test_the_avatars_areas_reach_a_fast_walkers_step_and_grow_as_the_planners_do(height_m):
    from footfall.client.avatar import FORWARD_REACH_RATIO
    from footfall.solver.planner import Planner, PlannerConfig, default_regions
    from footfall.solver.step_plan import PlannerInput

    config = Avatar(AvatarConfig(height_m=height_m)).planner_config
    spec = PlannerConfig.for_body(height_m)
    ours, theirs = default_regions(config), default_regions(spec)
    reach = [float(area[:, 0].max()) for area in ours]
    assert reach[-1] == pytest.approx(FORWARD_REACH_RATIO * config.leg_length_m)
    # the same forward growth per level as the planner's 16 levels over one leg
    growth = np.diff([float(area[:, 0].max()) for area in theirs])
    assert np.allclose(np.diff(reach), growth[0], rtol=0.01)
    # a walker whose capture point is 1.15 legs ahead lands there, not a leg ahead
    leg = config.leg_length_m
    omega = math.sqrt(9.81 / (0.55 * height_m))
    ahead = 1.15 * leg
    planner_input = PlannerInput(
        com_position=np.array([0.3 * leg, 0.0, 0.55 * height_m]),
        com_velocity=np.array([(ahead - 0.3 * leg) * omega, 0.0, 0.0]),
        zmp=np.zeros(2),
        support_polygon=np.array([[-0.12, -0.05], [0.12, -0.05], [0.12, 0.05], [-0.12, 0.05]]),
        support_centre=np.zeros(3),
        heading=0.0,
        swing_side=1,
    )
    landing = Planner(config).plan(planner_input).landing
    clipped = Planner(spec).plan(planner_input).landing
    assert landing[0] == pytest.approx(ahead, abs=0.05 * leg)
    assert clipped[0] <= leg + 1e-9
