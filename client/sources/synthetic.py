"""Synthetic upper-body tracking for the paper's experiments (deterministic).

Four motions (``SYNTHETIC_MOTIONS``), each a smooth model (closed form, or
for the walks by default an inverted pendulum solved over the whole motion) of a
walking or working human of height ``H`` (default 1.75 m), giving head, hand
and pelvis positions AND orientations (``footfall.client.tracking`` conventions: world
z up; part frames x forward, y left, z up for an upright actor; hands in the
palms-down T-pose frame). Randomness (phases, small cadence and amplitude
variations, optional tracking noise) comes only from ``seed``.

Body model (fractions of ``H``, anthropometric averages): waist tracker at
0.53 H, head tracker (HMD) at 0.935 H, shoulders at 0.82 H and ±0.115 H,
wrists hanging at 0.485 H.

* ``figure8``: ideal double loop. The path is a lemniscate of Gerono
  ``x = a sin θ, y = a sin θ cos θ`` with ``a = size / 2`` (default size
  4 m: 4 m x 2 m, tightest radius ``a``), walked at ``speed`` (default
  1.0 m/s) at the cadence ``cadence`` (default ``1.0 + 0.7 v`` steps/s with
  a seeded ±3 % variation: 1.7 steps/s, 0.59 m steps at 1 m/s; 1.9 steps/s
  at 1.3 m/s). Two models (option ``model``):

  - ``ipm`` (default): what an inverted pendulum (SPEC §1) can actually do,
    see ``footfall.client.sources.ipm_walk``. Footprints alternate ±0.09 (H / 1.75)
    ``sway`` m beside the path (first stance foot seeded); 1 s standing on
    both feet with the CoM at rest between them, a 0.6 s weight shift, as
    many steps as fit (the first two and last two shorter; the last closes
    the feet side by side), a 0.6 s weight shift back and standing to the
    end. The ZMP rolls 4 cm heel to toe on the stance footprint in single
    support and moves linearly to the next one in double support (20 % of
    each step period, so 20 % of a gait cycle in all). The pelvis (the CoM
    proxy) bobs ±1.25 cm (highest at mid single support) and its horizontal
    motion solves the IPM for that height: its measured ZMP (SPEC §1) is
    the planned one. Ground-truth feet (``truth``: ankle and toe points)
    stand on the footprints and swing between them, so the mocap README's
    footstep rule finds one truth step per swing.
  - ``kinematic``: the closed-form model, the CoM moved along the
    path at constant speed after 1 s of standing and a 1.5 s smooth start,
    with a 1.5 s smooth stop and 1 s of standing at the end (its ZMP follows
    the CoM at walking speed, so no footstep sequence can hold it: kept for
    comparison). Gait phase φ advances at the cadence. The pelvis sways
    laterally ``0.02 sin(π φ)`` m (one period per stride, toward the stance
    foot: 4 cm peak to peak), bobs vertically ``-0.015 cos(2π φ)`` m (twice
    per stride, 3 cm peak to peak), surges ``0.01 sin(2π φ)`` m; no truth
    feet.

  Both: the pelvis rotates ±5° in yaw and ±3° in roll per stride and faces
  along the path; all oscillations scale with ``sway`` and vanish when
  standing. The head follows (kinematic: with 60 % of the lateral sway),
  leans 3 cm forward when walking and looks 10° down; the hands swing ±15°
  about the shoulders in anti-phase with the legs.
* ``figure8-height``: ``figure8`` whose whole body moves down and up by
  ``depth`` (default 0.25 m) with period ``period`` (default 8 s),
  ``z -= depth (1 - cos(2π t' / period)) / 2``, from the first lift-off on
  (``ipm``; the pendulum's horizontal motion is solved with that height) or
  from 2.5 s on (``kinematic``).
* ``standing``: quiet stance at a bench in front (+x). The pelvis sways
  with a sum of three seeded sinusoids (0.1–0.6 Hz; about 5 mm RMS
  fore-aft, 3 mm sideways), the head (looking 30° down at the bench) with
  1.5 times that; the hands work at 0.55 H, 0.35 m in front, with small
  seeded motions (0.2–1.0 Hz, 5–8 cm) and a reach 0.3 m sideways with one
  hand every ``period`` seconds (default 6 s), which shifts the pelvis 1 cm
  that way. The feet do not need to move.
* ``squat``: repeated squats alternating with pick-ups, one every
  ``period`` seconds (default 4 s): the pelvis goes down by ``depth``
  (default 0.40 m) and 0.06 m back with a smooth (raised-cosine) profile,
  the trunk leans forward up to 45° (the head moves forward and down with
  it); on squats the arms reach forward at shoulder height, on pick-ups the
  hands go toward the floor 0.35 m in front, both as far as the actor's arms
  reach (``REACH_FRACTION`` of the straight arm).

Options of ``synthetic:NAME?key=value&...``: ``duration`` (s), ``speed``
(m/s), ``size`` (m), ``height`` (m, of the actor), ``sway`` (scale),
``depth`` (m), ``period`` (s), ``noise`` (m, standard deviation of white
tracking noise added to positions, default 0), ``cadence`` (steps/s, 0 =
from the speed), ``model`` (``ipm`` or ``kinematic``) and ``x``, ``y`` (m,
where the motion's origin stands in the world; default 0, 0), e.g.
``synthetic:figure8?model=kinematic`` or ``synthetic:standing?y=2.5``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from footfall.client.sources.ipm_walk import (
    MIN_SOLVE_RATE_HZ,
    FootstepPlan,
    GaitParameters,
    Path,
    ipm_walk,
    plan_footsteps,
    truth_feet,
)
from footfall.client.sources.rotations import (
    matrix_from_quaternion,
    quaternion_from_axis_angle,
    quaternion_from_matrix,
    quaternion_multiply,
    slerp,
    yaw_quaternion,
)
from footfall.client.tracking import (
    HEAD,
    LEFT_HAND,
    PELVIS,
    RIGHT_HAND,
    TRUTH_PARTS,
    TrackingRecording,
)

PELVIS_FRACTION = 0.53
HEAD_FRACTION = 0.935
SHOULDER_FRACTION = 0.82
SHOULDER_HALF_WIDTH_FRACTION = 0.115
WRIST_FRACTION = 0.485
REACH_FRACTION = 0.97
"""Farthest a reaching hand gets from its shoulder, as a fraction of the straight arm."""

X_AXIS = np.array([1.0, 0.0, 0.0])
Y_AXIS = np.array([0.0, 1.0, 0.0])


@dataclass(frozen=True)
class SyntheticOptions:
    """Parameters of a synthetic motion (see the module docstring).

    Attributes:
        duration_s: Length of the motion, in s.
        speed_mps: Walking speed, in m/s.
        size_m: Length of the figure-eight, in m.
        height_m: Height of the actor, in m.
        sway: Scale of the gait oscillations (0 = none).
        depth_m: Height variation (figure8-height) or squat depth, in m.
        period_s: Period of the height variation, squats or reaches, in s.
        noise_m: Standard deviation of white noise added to positions, in m.
        cadence_steps_per_s: Steps per second of the walking motions; 0 means
            ``1.0 + 0.7 speed`` (1.7 steps/s at 1 m/s, 1.9 at 1.3 m/s) with a
            seeded ±3 % variation.
        model: ``"ipm"`` (dynamically consistent walking, the default) or
            ``"kinematic"`` (the closed-form sway model) for ``figure8`` and
            ``figure8-height``; ``standing`` and ``squat`` ignore it (they
            have only their closed-form model).
        origin_x_m: World x of the motion's origin (the figure-eight's
            centre, the standing spot), in m.
        origin_y_m: World y of the motion's origin, in m.
    """

    duration_s: float = 30.0
    speed_mps: float = 1.0
    size_m: float = 4.0
    height_m: float = 1.75
    sway: float = 1.0
    depth_m: float = 0.25
    period_s: float = 8.0
    noise_m: float = 0.0
    cadence_steps_per_s: float = 0.0
    model: str = "ipm"
    origin_x_m: float = 0.0
    origin_y_m: float = 0.0

    def __post_init__(self) -> None:
        if self.model not in MODELS:
            raise ValueError(f"model: expected one of {', '.join(MODELS)}, got {self.model!r}")
        cadence = self.cadence_steps_per_s
        if not (
            isinstance(cadence, int | float)
            and np.isfinite(cadence)
            and (cadence == 0 or 0.5 <= cadence <= 4.0)
        ):
            raise ValueError(
                f"cadence_steps_per_s: expected 0 (from the speed) or a number in [0.5, 4.0], "
                f"got {cadence!r}"
            )
        limits = {
            "duration_s": (0.1, 24 * 3600.0),
            "speed_mps": (0.0, 5.0),
            "size_m": (0.5, 100.0),
            "height_m": (0.5, 2.5),
            "sway": (0.0, 10.0),
            "depth_m": (0.0, 1.5),
            "period_s": (0.5, 3600.0),
            "noise_m": (0.0, 1.0),
            "origin_x_m": (-1000.0, 1000.0),
            "origin_y_m": (-1000.0, 1000.0),
        }
        for name, (low, high) in limits.items():
            value = getattr(self, name)
            if not (isinstance(value, int | float) and np.isfinite(value) and low <= value <= high):
                raise ValueError(f"{name}: expected a number in [{low}, {high}], got {value!r}")


MODELS: tuple[str, ...] = ("ipm", "kinematic")
"""Walking models: inverted-pendulum consistent, or closed-form kinematic."""

OPTION_KEYS: dict[str, str] = {
    "duration": "duration_s",
    "speed": "speed_mps",
    "size": "size_m",
    "height": "height_m",
    "sway": "sway",
    "depth": "depth_m",
    "period": "period_s",
    "noise": "noise_m",
    "cadence": "cadence_steps_per_s",
    "model": "model",
    "x": "origin_x_m",
    "y": "origin_y_m",
}
"""Query keys of a ``synthetic:`` spec and the option each sets."""

DEFAULTS: dict[str, SyntheticOptions] = {
    "figure8": SyntheticOptions(duration_s=30.0),
    "standing": SyntheticOptions(duration_s=30.0, speed_mps=0.0, period_s=6.0),
    "figure8-height": SyntheticOptions(duration_s=30.0, depth_m=0.25, period_s=8.0),
    "squat": SyntheticOptions(duration_s=24.0, speed_mps=0.0, depth_m=0.40, period_s=4.0),
}

IPM_MOTIONS: tuple[str, ...] = ("figure8", "figure8-height")
"""Motions with an inverted-pendulum (``model=ipm``) generator; the others ignore ``model``."""


def parse_options(motion: str, query: dict[str, str]) -> SyntheticOptions:
    """Options of ``motion`` from the query of a spec, on top of its defaults.

    Raises:
        ValueError: On an unknown motion, an unknown key or a bad value.
    """
    if motion not in DEFAULTS:
        raise ValueError(f"motion: expected one of {', '.join(DEFAULTS)}, got {motion!r}")
    values: dict[str, float | str] = {}
    for key, text in query.items():
        if key not in OPTION_KEYS:
            raise ValueError(
                f"synthetic option: expected one of {', '.join(OPTION_KEYS)}, got {key!r}"
            )
        if key == "model":
            values["model"] = text
            continue
        try:
            values[OPTION_KEYS[key]] = float(text)
        except ValueError:
            raise ValueError(f"synthetic option {key}: expected a number, got {text!r}") from None
    return replace(DEFAULTS[motion], **values)  # type: ignore[arg-type]


def _smoothstep(x: np.ndarray) -> np.ndarray:
    """C1 ramp from 0 (x <= 0) to 1 (x >= 1): ``(1 - cos(π x)) / 2``."""
    return 0.5 * (1.0 - np.cos(np.pi * np.clip(x, 0.0, 1.0)))


def _frame(columns: tuple[np.ndarray, np.ndarray, np.ndarray]) -> np.ndarray:
    """Rotation matrix ``(3, 3)`` with the given columns."""
    return np.stack(columns, axis=1)


LEFT_HAND_HANGING = _frame((X_AXIS, np.array([0.0, 0.0, -1.0]), Y_AXIS))
"""Left hand frame with the arm hanging: thumb forward, fingers down, back of hand left."""
RIGHT_HAND_HANGING = _frame((X_AXIS, np.array([0.0, 0.0, 1.0]), -Y_AXIS))
"""Right hand frame with the arm hanging: thumb forward, fingers down, back of hand right."""
LEFT_HAND_PALM_DOWN = _frame((-Y_AXIS, X_AXIS, np.array([0.0, 0.0, 1.0])))
"""Left hand palm down, fingers forward."""
RIGHT_HAND_PALM_DOWN = _frame((Y_AXIS, -X_AXIS, np.array([0.0, 0.0, 1.0])))
"""Right hand palm down, fingers forward."""


class _Body:
    """Arrays being filled for one motion: ``(T, 4, 3)`` positions, ``(T, 4, 4)`` quaternions."""

    def __init__(self, count: int) -> None:
        self.positions = np.zeros((count, 4, 3))
        self.orientations = np.zeros((count, 4, 4))
        self.truth = np.full((count, len(TRUTH_PARTS), 3), np.nan)


def _local_to_world(yaw: np.ndarray, local: np.ndarray) -> np.ndarray:
    """Rotate body-frame vectors ``(T, 3)`` by ``yaw`` ``(T,)`` about z."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack(
        (c * local[:, 0] - s * local[:, 1], s * local[:, 0] + c * local[:, 1], local[:, 2]), axis=1
    )


def _gerono_path(size_m: float, samples: int = 4001) -> tuple[np.ndarray, np.ndarray]:
    """Arc length ``(S,)`` and points ``(S, 2)`` of one lemniscate of Gerono lap."""
    a = 0.5 * size_m
    theta = np.linspace(0.0, 2.0 * np.pi, samples)
    points = np.stack((a * np.sin(theta), a * np.sin(theta) * np.cos(theta)), axis=1)
    arc = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))))
    return arc, points


def _walk(
    times: np.ndarray, options: SyntheticOptions, rng: np.random.Generator, body: _Body
) -> np.ndarray:
    """Fill ``body`` with figure-eight walking; returns the walking activity ``(T,)`` in [0, 1]."""
    height = options.height_m
    duration = options.duration_s
    speed_profile = options.speed_mps * (
        _smoothstep((times - 1.0) / 1.5) * _smoothstep((duration - 1.0 - times) / 1.5)
    )
    dt = np.diff(times, prepend=times[0])
    distance = np.cumsum(speed_profile * dt)
    arc, points = _gerono_path(options.size_m)
    lap = arc[-1]
    along = np.mod(distance, lap)
    x = np.interp(along, arc, points[:, 0])
    y = np.interp(along, arc, points[:, 1])
    tangent = np.stack((np.gradient(points[:, 0], arc), np.gradient(points[:, 1], arc)), axis=1)
    heading_x = np.interp(along, arc, tangent[:, 0])
    heading_y = np.interp(along, arc, tangent[:, 1])
    yaw = np.unwrap(np.arctan2(heading_y, heading_x))

    activity = speed_profile / max(options.speed_mps, 1e-9)
    cadence = (1.0 + 0.7 * speed_profile) * (1.0 + 0.03 * rng.uniform(-1.0, 1.0))
    phase = np.cumsum(cadence * dt) + rng.uniform(0.0, 2.0)
    amplitude = options.sway * activity
    lateral = 0.02 * amplitude * np.sin(np.pi * phase)
    vertical = -0.015 * amplitude * np.cos(2.0 * np.pi * phase)
    surge = 0.01 * amplitude * np.sin(2.0 * np.pi * phase)
    pelvis_yaw = yaw + np.radians(5.0) * amplitude * np.sin(np.pi * phase)
    pelvis_roll = np.radians(3.0) * amplitude * np.cos(np.pi * phase)

    centre = np.stack((x, y, np.zeros_like(x)), axis=1)
    pelvis_local = np.stack((surge, lateral, PELVIS_FRACTION * height + vertical), axis=1)
    body.positions[:, PELVIS] = centre + _local_to_world(yaw, pelvis_local)
    body.orientations[:, PELVIS] = quaternion_multiply(
        yaw_quaternion(pelvis_yaw), quaternion_from_axis_angle(X_AXIS, pelvis_roll)
    )

    head_local = np.stack(
        (0.03 * activity + surge, 0.6 * lateral, HEAD_FRACTION * height + vertical), axis=1
    )
    body.positions[:, HEAD] = centre + _local_to_world(yaw, head_local)
    body.orientations[:, HEAD] = quaternion_multiply(
        yaw_quaternion(yaw), quaternion_from_axis_angle(Y_AXIS, np.radians(10.0))
    )

    swing_amplitude = np.radians(15.0) * (1.0 + 0.2 * rng.uniform(-1.0, 1.0))
    arm = (SHOULDER_FRACTION - WRIST_FRACTION) * height
    for index, side, hanging in (
        (LEFT_HAND, 1.0, LEFT_HAND_HANGING),
        (RIGHT_HAND, -1.0, RIGHT_HAND_HANGING),
    ):
        beta = -side * swing_amplitude * amplitude * np.sin(np.pi * phase)
        local = np.stack(
            (
                arm * np.sin(beta) + surge,
                side * SHOULDER_HALF_WIDTH_FRACTION * height + 0.8 * lateral,
                SHOULDER_FRACTION * height - arm * np.cos(beta) + vertical,
            ),
            axis=1,
        )
        body.positions[:, index] = centre + _local_to_world(yaw, local)
        swing = matrix_from_quaternion(quaternion_from_axis_angle(Y_AXIS, -beta))
        hand = quaternion_from_matrix(swing @ hanging)
        body.orientations[:, index] = quaternion_multiply(yaw_quaternion(yaw), hand)
    return activity


def _smootherstep(x: np.ndarray) -> np.ndarray:
    """C2 ramp from 0 (x <= 0) to 1 (x >= 1): ``6x⁵ − 15x⁴ + 10x³``."""
    x = np.clip(x, 0.0, 1.0)
    return x**3 * (10.0 - 15.0 * x + 6.0 * x**2)


def _solve_grid(times: np.ndarray) -> tuple[np.ndarray, int]:
    """Uniform grid the IPM is solved on (the samples refined to >= MIN_SOLVE_RATE_HZ)."""
    if len(times) < 2:
        return times, 1
    rate = 1.0 / float(times[1] - times[0])
    factor = max(1, int(np.ceil(MIN_SOLVE_RATE_HZ / rate - 1e-9)))
    return np.arange((len(times) - 1) * factor + 1) / (rate * factor), factor


def plan_walk(
    options: SyntheticOptions, rng: np.random.Generator
) -> tuple[Path, GaitParameters, FootstepPlan]:
    """Path, gait parameters and footstep plan of an ``ipm`` figure-eight walk (seeded)."""
    scale = options.height_m / 1.75
    cadence = options.cadence_steps_per_s
    jitter = 1.0 + 0.03 * rng.uniform(-1.0, 1.0)
    if cadence == 0:
        cadence = (1.0 + 0.7 * options.speed_mps) * jitter
    gait = GaitParameters(
        speed_mps=options.speed_mps,
        cadence_steps_per_s=cadence,
        lateral_m=0.09 * scale * options.sway,
        roll_m=0.02 * scale,
        first_side=1 if rng.uniform() < 0.5 else -1,
    )
    path = Path(*_gerono_path(options.size_m))
    plan = plan_footsteps(path, options.duration_s, gait, PELVIS_FRACTION * options.height_m)
    return path, gait, plan


def walk_height(
    times: np.ndarray, options: SyntheticOptions, plan: FootstepPlan, depth_m: float
) -> np.ndarray:
    """Pelvis height ``(T,)`` of an ``ipm`` walk: bob and height variation, in m.

    The pelvis is highest at mid single support and lowest at mid double
    support (``bob = 0.0125 (H / 1.75) sway`` m amplitude, 2.5 cm peak to
    peak), ramped in (C2) over the first two steps and out over the last two.
    With ``depth_m`` the whole body moves down and up by it with period
    ``period_s``, from the first lift-off on.
    """
    height = options.height_m
    z = np.full(len(times), PELVIS_FRACTION * height)
    if plan.steps:
        period = plan.period_s
        first, last = float(plan.lift_times[0]), float(plan.land_times[-1])
        middle = first + 0.5 * (plan.land_times[0] - first)
        envelope = _smootherstep((times - first) / (2 * period)) * _smootherstep(
            (last - times) / (2 * period)
        )
        bob = 0.0125 * (height / 1.75) * options.sway
        z += bob * envelope * np.cos(2.0 * np.pi * (times - middle) / period)
    start = float(plan.lift_times[0]) if plan.steps else plan.start_s
    if depth_m > 0:
        z -= (
            depth_m
            * 0.5
            * (1.0 - np.cos(2.0 * np.pi * np.clip(times - start, 0.0, None) / options.period_s))
        )
    return z


def _walk_ipm(
    times: np.ndarray,
    options: SyntheticOptions,
    rng: np.random.Generator,
    body: _Body,
    depth_m: float,
) -> None:
    """Fill ``body`` (and its truth feet) with an inverted-pendulum figure-eight walk."""
    height = options.height_m
    path, gait, plan = plan_walk(options, rng)
    grid, factor = _solve_grid(times)
    z_grid = walk_height(grid, options, plan, depth_m)
    walk = ipm_walk(grid, z_grid, plan, gait.roll_m, gait.transfer_s)
    com = walk.com[::factor]
    z = z_grid[::factor]
    yaw = path.heading(walk.progress[::factor])
    if plan.steps:
        first, last = float(plan.lift_times[0]), float(plan.land_times[-1])
        middle = first + 0.5 * (plan.land_times[0] - first)
        activity = _smootherstep((times - first) / (2 * plan.period_s)) * _smootherstep(
            (last - times) / (2 * plan.period_s)
        )
        phase = (times - middle) / plan.period_s
    else:
        activity = np.zeros(len(times))
        phase = np.zeros(len(times))
    amplitude = options.sway * activity
    side = float(gait.first_side)
    # Pelvis: the swing side's hip forward (yaw) and down (roll), ±5° and ±3°.
    pelvis_yaw = yaw + np.radians(5.0) * amplitude * side * np.sin(np.pi * phase)
    pelvis_roll = np.radians(3.0) * amplitude * side * np.cos(np.pi * phase)
    pelvis = np.column_stack((com, z))
    body.positions[:, PELVIS] = pelvis
    body.orientations[:, PELVIS] = quaternion_multiply(
        yaw_quaternion(pelvis_yaw), quaternion_from_axis_angle(X_AXIS, pelvis_roll)
    )
    zeros = np.zeros(len(times))
    head_local = np.stack(
        (0.03 * activity, zeros, np.full(len(times), (HEAD_FRACTION - PELVIS_FRACTION) * height)),
        axis=1,
    )
    body.positions[:, HEAD] = pelvis + _local_to_world(yaw, head_local)
    body.orientations[:, HEAD] = quaternion_multiply(
        yaw_quaternion(yaw), quaternion_from_axis_angle(Y_AXIS, np.radians(10.0))
    )
    swing_amplitude = np.radians(15.0) * (1.0 + 0.2 * rng.uniform(-1.0, 1.0))
    arm = (SHOULDER_FRACTION - WRIST_FRACTION) * height
    for index, hand_side, hanging in (
        (LEFT_HAND, 1.0, LEFT_HAND_HANGING),
        (RIGHT_HAND, -1.0, RIGHT_HAND_HANGING),
    ):
        # Arms swing opposite to the legs: forward when the other leg lands ahead.
        beta = hand_side * side * swing_amplitude * amplitude * np.sin(np.pi * phase)
        local = np.stack(
            (
                arm * np.sin(beta),
                np.full(len(times), hand_side * SHOULDER_HALF_WIDTH_FRACTION * height),
                (SHOULDER_FRACTION - PELVIS_FRACTION) * height - arm * np.cos(beta),
            ),
            axis=1,
        )
        body.positions[:, index] = pelvis + _local_to_world(yaw, local)
        swing = matrix_from_quaternion(quaternion_from_axis_angle(Y_AXIS, -beta))
        hand = quaternion_from_matrix(swing @ hanging)
        body.orientations[:, index] = quaternion_multiply(yaw_quaternion(yaw), hand)
    body.truth = truth_feet(times, plan, height / 1.75)


def _figure8(times: np.ndarray, options: SyntheticOptions, rng: np.random.Generator) -> _Body:
    body = _Body(len(times))
    if options.model == "ipm":
        _walk_ipm(times, options, rng, body, 0.0)
    else:
        _walk(times, options, rng, body)
    return body


def _figure8_height(
    times: np.ndarray, options: SyntheticOptions, rng: np.random.Generator
) -> _Body:
    body = _Body(len(times))
    if options.model == "ipm":
        _walk_ipm(times, options, rng, body, options.depth_m)
        return body
    _walk(times, options, rng, body)
    start = 2.5
    drop = (
        options.depth_m
        * 0.5
        * (1.0 - np.cos(2.0 * np.pi * np.clip(times - start, 0.0, None) / options.period_s))
    )
    body.positions[:, :, 2] -= drop[:, None]
    return body


def _sway(
    times: np.ndarray, rng: np.random.Generator, rms_m: float, low_hz: float, high_hz: float
) -> np.ndarray:
    """Sum of three sinusoids with seeded frequencies and phases, RMS ``rms_m``."""
    frequencies = rng.uniform(low_hz, high_hz, 3)
    phases = rng.uniform(0.0, 2.0 * np.pi, 3)
    weights = rng.uniform(0.5, 1.0, 3)
    weights *= rms_m / np.sqrt(0.5 * np.sum(weights**2))
    return np.sum(
        weights[:, None] * np.sin(2.0 * np.pi * frequencies[:, None] * times + phases[:, None]),
        axis=0,
    )


def _standing(times: np.ndarray, options: SyntheticOptions, rng: np.random.Generator) -> _Body:
    height = options.height_m
    body = _Body(len(times))
    scale = options.sway
    fore_aft = scale * _sway(times, rng, 0.005, 0.1, 0.6)
    sideways = scale * _sway(times, rng, 0.003, 0.1, 0.6)
    bob = scale * _sway(times, rng, 0.001, 0.1, 0.6)

    # Reaches: every period, one seeded hand goes 0.3 m sideways and back in 2 s.
    reach = np.zeros((len(times), 2))
    count = int(times[-1] // options.period_s) + 1
    for k in range(1, count + 1):
        start = k * options.period_s - 1.0 + rng.uniform(-0.5, 0.5)
        hand = int(rng.integers(0, 2))
        profile = np.sin(np.pi * np.clip((times - start) / 2.0, 0.0, 1.0)) ** 2
        reach[:, hand] += profile
    reach_shift = 0.01 * (reach[:, 0] - reach[:, 1])

    body.positions[:, PELVIS] = np.stack(
        (fore_aft, sideways + reach_shift, PELVIS_FRACTION * height + bob), axis=1
    )
    body.orientations[:, PELVIS] = np.array([1.0, 0.0, 0.0, 0.0])
    body.positions[:, HEAD] = np.stack(
        (
            0.10 + 1.5 * fore_aft,
            1.5 * (sideways + reach_shift),
            HEAD_FRACTION * height - 0.03 + bob,
        ),
        axis=1,
    )
    body.orientations[:, HEAD] = quaternion_from_axis_angle(Y_AXIS, np.radians(30.0))
    for index, side, frame in (
        (LEFT_HAND, 1.0, LEFT_HAND_PALM_DOWN),
        (RIGHT_HAND, -1.0, RIGHT_HAND_PALM_DOWN),
    ):
        work = np.stack(
            (
                _sway(times, rng, 0.05, 0.2, 1.0),
                _sway(times, rng, 0.05, 0.2, 1.0),
                _sway(times, rng, 0.02, 0.2, 1.0),
            ),
            axis=1,
        )
        extent = reach[:, 0 if side > 0 else 1]
        body.positions[:, index] = (
            np.array([0.35, side * 0.15, 0.55 * height])
            + work
            + np.stack((fore_aft, sideways + side * 0.3 * extent, bob), axis=1)
        )
        body.orientations[:, index] = quaternion_from_matrix(frame)
    return body


def _squat(times: np.ndarray, options: SyntheticOptions, rng: np.random.Generator) -> _Body:
    height = options.height_m
    body = _Body(len(times))
    period = options.period_s
    cycle = np.floor(times / period)
    within = (times - cycle * period) / period
    # Raised cosine down and up over the middle 80 % of each cycle.
    depth_fraction = np.sin(np.pi * np.clip((within - 0.1) / 0.8, 0.0, 1.0)) ** 2
    depth_fraction *= 1.0 + 0.05 * rng.uniform(-1.0, 1.0)
    pick_up = (cycle % 2) == 1
    pelvis_z = PELVIS_FRACTION * height - options.depth_m * depth_fraction
    lean = np.radians(45.0) * depth_fraction
    trunk = (HEAD_FRACTION - PELVIS_FRACTION) * height
    pelvis = np.stack((-0.06 * depth_fraction, np.zeros_like(times), pelvis_z), axis=1)
    body.positions[:, PELVIS] = pelvis
    body.orientations[:, PELVIS] = quaternion_from_axis_angle(Y_AXIS, 0.5 * lean)
    head = pelvis + np.stack((trunk * np.sin(lean), np.zeros_like(times), trunk * np.cos(lean)), 1)
    body.positions[:, HEAD] = head
    body.orientations[:, HEAD] = quaternion_from_axis_angle(Y_AXIS, lean + np.radians(10.0))
    shoulder_z = pelvis_z + (SHOULDER_FRACTION - PELVIS_FRACTION) * height * np.cos(lean)
    shoulder_x = pelvis[:, 0] + (SHOULDER_FRACTION - PELVIS_FRACTION) * height * np.sin(lean)
    arm = (SHOULDER_FRACTION - WRIST_FRACTION) * height
    for index, side, hanging, forward in (
        (LEFT_HAND, 1.0, LEFT_HAND_HANGING, LEFT_HAND_PALM_DOWN),
        (RIGHT_HAND, -1.0, RIGHT_HAND_HANGING, RIGHT_HAND_PALM_DOWN),
    ):
        hanging_position = np.stack(
            (
                shoulder_x,
                np.full_like(times, side * SHOULDER_HALF_WIDTH_FRACTION * height),
                shoulder_z - arm,
            ),
            axis=1,
        )
        reach_position = np.where(
            pick_up[:, None],
            np.stack(
                (
                    np.full_like(times, 0.35),
                    np.full_like(times, side * 0.12),
                    np.full_like(times, 0.05),
                ),
                axis=1,
            ),
            np.stack((shoulder_x + arm, np.full_like(times, side * 0.15), shoulder_z), axis=1),
        )
        # as far as the arms reach: the actor's own arm, from its shoulder at that moment
        shoulder = np.stack(
            (shoulder_x, np.full_like(times, side * SHOULDER_HALF_WIDTH_FRACTION * height),
             shoulder_z), axis=1,
        )  # fmt: skip
        toward = reach_position - shoulder
        distance = np.linalg.norm(toward, axis=1, keepdims=True)
        reach_position = shoulder + toward * np.minimum(1.0, REACH_FRACTION * arm / distance)
        weight = depth_fraction[:, None]
        body.positions[:, index] = (1.0 - weight) * hanging_position + weight * reach_position
        q_hanging = quaternion_from_matrix(hanging)
        q_forward = quaternion_from_matrix(forward)
        body.orientations[:, index] = slerp(
            np.broadcast_to(q_hanging, (len(times), 4)),
            np.broadcast_to(q_forward, (len(times), 4)),
            depth_fraction,
        )
    return body


GENERATORS: dict[str, Callable[[np.ndarray, SyntheticOptions, np.random.Generator], _Body]] = {
    "figure8": _figure8,
    "standing": _standing,
    "figure8-height": _figure8_height,
    "squat": _squat,
}

SYNTHETIC_MOTIONS: tuple[str, ...] = tuple(GENERATORS)
"""Names of the synthetic motions, for ``open_source``."""


def generate(
    motion: str, options: SyntheticOptions | None = None, *, rate_hz: float = 100.0, seed: int = 0
) -> TrackingRecording:
    """Generate a synthetic motion sampled at ``rate_hz``.

    Args:
        motion: One of ``SYNTHETIC_MOTIONS``.
        options: Parameters; the motion's defaults when ``None``.
        rate_hz: Sample rate, in Hz.
        seed: Seed of every random choice; the same seed gives the same motion.

    Returns:
        The recording; ``truth`` holds the feet of the ``ipm`` walks (ankle
        and toe points, see ``footfall.client.sources.ipm_walk.truth_feet``) and is
        NaN for the other motions (their feet do not need to move, or have
        no model).

    Raises:
        ValueError: On an unknown motion or a non-positive rate.
    """
    if motion not in GENERATORS:
        raise ValueError(f"motion: expected one of {', '.join(GENERATORS)}, got {motion!r}")
    if not (np.isfinite(rate_hz) and rate_hz > 0):
        raise ValueError(f"rate_hz: expected a finite value > 0, got {rate_hz!r}")
    options = options or DEFAULTS[motion]
    count = int(np.floor(options.duration_s * rate_hz + 1e-6)) + 1
    times = np.arange(count) / rate_hz
    rng = np.random.default_rng(seed)
    body = GENERATORS[motion](times, options, rng)
    positions = body.positions
    truth = body.truth
    origin = np.array([options.origin_x_m, options.origin_y_m, 0.0])
    if origin.any():
        positions = positions + origin
        truth = truth + origin
    if options.noise_m > 0:
        positions = positions + rng.normal(0.0, options.noise_m, positions.shape)
    return TrackingRecording(
        times=times,
        positions=positions,
        orientations=body.orientations,
        truth=truth,
        name=motion,
        flags=np.zeros(count, dtype=np.int64),
    )
