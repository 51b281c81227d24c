"""The ``procedural`` baseline: stepping as VR toolkits do it (SPEC §7), no pendulum.

What users of VR avatar toolkits get today (Final IK's VRIK locomotion is the
model): a foot steps when the body's ground point, predicted a little ahead
along its velocity, leaves the support by more than a distance, or when the
body turns past an angle from the stance foot; it lands where that predicted
point is, beside it by half the stance width; the step is quicker when the
body moves faster. No balance is reasoned about: it is the yardstick that
says what the capture problem adds.

``ProceduralPlanner`` answers the gait's ``plan(PlannerInput) -> StepPlan``
like ``footfall.solver.planner.Planner``, so it runs through the same gait and
body: ``captured`` means "no step needed", ``feasible`` a step to take.

Frames and units: world frame, SI units (m, s, rad), z up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from footfall.solver.polygons import halfplanes, project_inside_halfplanes
from footfall.solver.step_plan import PlannerInput, StepPlan

REFERENCE_HEIGHT_M = 1.75
"""Body height the default lengths of ``ProceduralConfig`` are given for, in m."""


@dataclass(frozen=True)
class ProceduralConfig:
    """The stepping rule of the ``procedural`` baseline (defaults for a 1.75 m body).

    Attributes:
        step_threshold_m: A step starts when the predicted ground point is
            farther than this from the support polygon (the hull of the soles
            in contact), in m.
        angle_threshold_rad: A step also starts when the waist heading turns
            farther than this from the stance foot's yaw, in rad.
        prediction_s: How far ahead along the CoM velocity the ground point
            is predicted, in s (VR toolkits' "velocity factor").
        max_prediction_m: Longest prediction offset, in m.
        foot_offset_m: Lateral distance of a landing from the predicted
            ground point, toward the swing foot's side, in m (half the
            stance width).
        step_rate_hz: Steps per second at walking speed and below: the step
            takes ``1 / step_rate_hz``.
        speed_reference_mps: Above this body speed the step rate grows in
            proportion to the speed, in m/s.
        g: Gravity, in m/s² (for the ω reported in the plan).
    """

    step_threshold_m: float = 0.10
    angle_threshold_rad: float = math.radians(45.0)
    prediction_s: float = 0.4
    max_prediction_m: float = 0.4
    foot_offset_m: float = 0.08
    step_rate_hz: float = 3.0
    speed_reference_mps: float = 1.0
    g: float = 9.81

    def __post_init__(self) -> None:
        for name in ("step_threshold_m", "prediction_s", "max_prediction_m", "foot_offset_m"):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0.0:
                raise ValueError(f"{name}: expected a finite value >= 0, got {value}")
        for name in ("step_rate_hz", "speed_reference_mps", "g"):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0.0:
                raise ValueError(f"{name}: expected a finite value > 0, got {value}")
        if not 0.0 < self.angle_threshold_rad <= math.pi:
            raise ValueError(
                f"angle_threshold_rad: expected a value in (0, pi], got {self.angle_threshold_rad}"
            )

    @classmethod
    def for_body(cls, height_m: float, **overrides: float) -> ProceduralConfig:
        """Default lengths scaled with the body height (times and angles are not).

        Raises:
            ValueError: a height outside (0.5, 2.5) m, or an invalid field.
        """
        if not isinstance(height_m, int | float) or not 0.5 < height_m < 2.5:
            raise ValueError(f"height_m: expected a body height in (0.5, 2.5) m, got {height_m!r}")
        scale = height_m / REFERENCE_HEIGHT_M
        base = cls()
        values = {
            name: getattr(base, name) * scale
            for name in ("step_threshold_m", "max_prediction_m", "foot_offset_m")
        }
        values.update(overrides)
        return cls(**values)


def predicted_ground_point(
    com_position: np.ndarray, com_velocity: np.ndarray, prediction_s: float, max_offset_m: float
) -> np.ndarray:
    """``(2,)`` CoM ground point moved ``prediction_s`` ahead, at most ``max_offset_m``, in m."""
    offset = np.asarray(com_velocity[:2], dtype=float) * prediction_s
    length = math.hypot(float(offset[0]), float(offset[1]))
    if length > max_offset_m > 0.0:
        offset *= max_offset_m / length
    elif max_offset_m == 0.0:
        offset[:] = 0.0
    return np.asarray(com_position[:2], dtype=float) + offset


def distance_outside(polygon: np.ndarray, point: np.ndarray) -> float:
    """Distance from ``point`` to a convex polygon, in m (0 inside; inf for no polygon)."""
    polygon = np.asarray(polygon, dtype=float)
    if len(polygon) < 3:
        return math.inf
    normals, offsets = halfplanes(polygon)
    if bool(np.all(normals @ point <= offsets)):
        return 0.0
    nearest = project_inside_halfplanes(normals, offsets, point, 0.0)
    if nearest is None:
        return math.inf
    return float(np.hypot(*(point - nearest)))


class ProceduralPlanner:
    """Answers ``plan(PlannerInput) -> StepPlan`` by the toolkit rule of the module docstring.

    Args:
        config: The rule's thresholds (``ProceduralConfig.for_body`` scales them).
    """

    def __init__(self, config: ProceduralConfig | None = None) -> None:
        self.config = config if config is not None else ProceduralConfig()
        if not isinstance(self.config, ProceduralConfig):
            raise ValueError(
                f"config: expected a ProceduralConfig, got {type(config).__name__}"
            )

    def plan(self, planner_input: PlannerInput) -> StepPlan:
        """``captured`` while no step is needed, else ``feasible`` with the landing.

        Raises:
            ValueError: a non-finite CoM state or heading.
        """
        config = self.config
        position = np.asarray(planner_input.com_position, dtype=float)
        velocity = np.asarray(planner_input.com_velocity, dtype=float)
        heading = float(planner_input.heading)
        if position.shape != (3,) or velocity.shape != (3,):
            raise ValueError(
                f"planner_input: expected (3,) CoM position and velocity, got "
                f"{position.shape} and {velocity.shape}"
            )
        if not (np.isfinite(position).all() and np.isfinite(velocity).all()
                and math.isfinite(heading)):
            raise ValueError("planner_input: expected a finite CoM state and heading")
        ground_z = float(planner_input.support_centre[2])
        omega = math.sqrt(config.g / max(float(position[2]) - ground_z, 1e-3))
        point = predicted_ground_point(
            position, velocity, config.prediction_s, config.max_prediction_m
        )
        away = distance_outside(planner_input.support_polygon, point)
        yaw = float(planner_input.support_yaw)
        turned = math.isfinite(yaw) and abs(
            (heading - yaw + math.pi) % (2.0 * math.pi) - math.pi
        ) > config.angle_threshold_rad
        zmp_initial = np.asarray(planner_input.zmp, dtype=float).copy()
        if away <= config.step_threshold_m and not turned:
            return StepPlan(
                status="captured",
                landing=np.array([point[0], point[1], ground_z]),
                duration_s=math.inf,
                alpha=1.0,
                omega_i=omega,
                region_index=-1,
                zmp_initial=zmp_initial,
            )
        left = np.array([-math.sin(heading), math.cos(heading)])
        landing = point + planner_input.swing_side * config.foot_offset_m * left
        speed = math.hypot(float(velocity[0]), float(velocity[1]))
        rate = config.step_rate_hz * max(1.0, speed / config.speed_reference_mps)
        return StepPlan(
            status="feasible",
            landing=np.array([landing[0], landing[1], ground_z]),
            duration_s=1.0 / rate,
            alpha=1.0,
            omega_i=omega,
            region_index=0,
            zmp_initial=zmp_initial,
        )
