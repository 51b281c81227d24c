"""Causal CoM state and heading estimation from the tracked upper body.

The CoM is taken as the tracked waist (SPEC §1/§4: c_i is the waist). Its
velocity and acceleration come from a steady-state Kalman filter of a
constant-acceleration model driven by white jerk (one per world axis, the
gain computed once from the discrete Riccati equation):

    x = (p, ṗ, p̈),  x_k = F(dt) x_k-1 + w,  z_k = p_k + v,
    w ~ jerk spectral density ``jerk_density`` (m²/s⁵), v ~ N(0, σ²).

With the defaults (σ = 1 mm, jerk density 30 m²/s⁵, 100 Hz) the position
estimate passes 0–10 Hz (gain 1.0–1.4), the acceleration estimate is
within 4 % of the true amplitude up to 4 Hz, and 1 mm of white tracking
noise leaves about 0.5 m/s² of noise on c̈ (0.03 m/s on ċ).
**Lag** (``ComEstimator.lag_s``, from the frequency response, and measured
on simulated sinusoids in ``tests/test_estimation.py``): the position has
none (< 2 ms); the velocity lags 2 ms at 1 Hz and 6 ms at 2 Hz (the step
frequency of walking); the acceleration lags 49 ms at 1–2 Hz. A
constant-velocity or constant-acceleration motion is followed without
steady-state error (type-3 filter). ``jerk_density`` trades lag for noise:
larger is faster and noisier (tabled in docs/experiments.md,
``ComEstimator(jerk_density=30)``).

Heading (rad, about world z, 0 = +x): from the pelvis quaternion when there
is one (``heading_from_quaternion``), else from positions
(``HeadingEstimator``): the direction of travel when walking, the hands'
left-right axis, the head's offset from the pelvis and the head quaternion,
blended and low-passed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from footfall.client.tracking import HEAD, LEFT_HAND, PELVIS, RIGHT_HAND


@dataclass(frozen=True)
class ComEstimate:
    """Filtered CoM state at one tick (world frame).

    Attributes:
        position: ``(3,)`` CoM position, in m.
        velocity: ``(3,)`` CoM velocity, in m/s.
        acceleration: ``(3,)`` CoM acceleration, in m/s².
        time_s: Time of the estimate, in s.
    """

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    time_s: float = float("nan")


def _transition(dt: float) -> np.ndarray:
    return np.array([[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])


def _process_noise(dt: float, jerk_density: float) -> np.ndarray:
    return jerk_density * np.array(
        [
            [dt**5 / 20.0, dt**4 / 8.0, dt**3 / 6.0],
            [dt**4 / 8.0, dt**3 / 3.0, dt**2 / 2.0],
            [dt**3 / 6.0, dt**2 / 2.0, dt],
        ]
    )


class ComEstimator:
    """Causal estimate of the CoM position, velocity and acceleration from the waist.

    Args:
        rate_hz: Nominal update rate the gain is designed for, in Hz.
        measurement_noise_m: Standard deviation of the waist tracking noise, in m.
        jerk_density: Spectral density of the white jerk of the motion model,
            in m²/s⁵ (larger: faster, noisier).
    """

    def __init__(
        self,
        rate_hz: float = 100.0,
        measurement_noise_m: float = 0.001,
        jerk_density: float = 30.0,
    ) -> None:
        for name, value in (
            ("rate_hz", rate_hz),
            ("measurement_noise_m", measurement_noise_m),
            ("jerk_density", jerk_density),
        ):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name}: expected a finite value > 0, got {value!r}")
        self.rate_hz = float(rate_hz)
        dt = 1.0 / self.rate_hz
        transition = _transition(dt)
        observation = np.array([[1.0, 0.0, 0.0]])
        noise = np.array([[measurement_noise_m**2]])
        predicted = scipy.linalg.solve_discrete_are(
            transition.T, observation.T, _process_noise(dt, jerk_density), noise
        )
        self.gain = (predicted @ observation.T / (observation @ predicted @ observation.T + noise))[
            :, 0
        ]
        """Steady-state Kalman gain ``(3,)`` for (position, velocity, acceleration)."""
        self._gains = tuple(float(k) for k in self.gain)
        # State per axis as plain floats: [position, velocity, acceleration] for x, y, z.
        self._state = [[0.0, 0.0, 0.0] for _ in range(3)]
        self._time = -math.inf
        self._started = False

    def reset(self) -> None:
        """Forget the state; the next update starts from rest at its position."""
        self._state = [[0.0, 0.0, 0.0] for _ in range(3)]
        self._time = -math.inf
        self._started = False

    def _estimate(self) -> ComEstimate:
        state = self._state
        return ComEstimate(
            np.array([state[0][0], state[1][0], state[2][0]]),
            np.array([state[0][1], state[1][1], state[2][1]]),
            np.array([state[0][2], state[1][2], state[2][2]]),
            float(self._time),
        )

    def update(self, time_s: float, waist_position: np.ndarray) -> ComEstimate:
        """Fold in one waist sample and return the current estimate.

        Never raises inside the loop for a bad sample: a time that does not
        advance returns the previous estimate, a non-finite position predicts
        without correcting.

        Args:
            time_s: Sample time, in s.
            waist_position: ``(3,)`` tracked waist position, world frame, in m.

        Returns:
            The estimate at ``time_s``.

        Raises:
            ValueError: When ``waist_position`` is not a ``(3,)`` array.
        """
        measurement = np.asarray(waist_position, dtype=float)
        if measurement.shape != (3,):
            raise ValueError(f"waist_position: expected shape (3,), got {measurement.shape}")
        values = measurement.tolist()
        time_s = float(time_s)
        finite = all(math.isfinite(v) for v in values)
        if not self._started:
            if not finite or not math.isfinite(time_s):
                return self._estimate()
            self._state = [[v, 0.0, 0.0] for v in values]
            self._time = time_s
            self._started = True
            return self._estimate()
        if not math.isfinite(time_s) or time_s <= self._time:
            return self._estimate()
        dt = time_s - self._time
        half_dt2 = 0.5 * dt * dt
        k_position, k_velocity, k_acceleration = self._gains
        for axis in range(3):
            position, velocity, acceleration = self._state[axis]
            position += velocity * dt + acceleration * half_dt2
            velocity += acceleration * dt
            if finite:
                innovation = values[axis] - position
                position += k_position * innovation
                velocity += k_velocity * innovation
                acceleration += k_acceleration * innovation
            self._state[axis] = [position, velocity, acceleration]
        self._time = time_s
        return self._estimate()

    def frequency_response(self, frequency_hz: float) -> tuple[complex, complex, complex]:
        """Steady-state responses of (position, velocity, acceleration) to a position sinusoid.

        Returns the complex gains from the measured position to each
        estimate, at ``frequency_hz``, for the nominal rate.
        """
        dt = 1.0 / self.rate_hz
        transition = _transition(dt)
        closed = (np.eye(3) - np.outer(self.gain, [1.0, 0.0, 0.0])) @ transition
        z_inverse = np.exp(-2j * np.pi * frequency_hz * dt)
        response = np.linalg.solve(np.eye(3) - closed * z_inverse, self.gain.astype(complex))
        return complex(response[0]), complex(response[1]), complex(response[2])

    def lag_s(self, frequency_hz: float) -> tuple[float, float, float]:
        """Time lag of the (position, velocity, acceleration) estimates at ``frequency_hz``, in s.

        The phase delay of each estimate relative to the true derivative of
        a sinusoidal waist motion, divided by the angular frequency.
        """
        omega = 2.0 * np.pi * frequency_hz
        lags = []
        for order, response in enumerate(self.frequency_response(frequency_hz)):
            ideal = (1j * omega) ** order
            phase = np.angle(response / ideal)
            lags.append(float(-phase / omega))
        return lags[0], lags[1], lags[2]


def heading_from_quaternion(q: np.ndarray) -> float:
    """Heading (rad) of a segment frame (x forward, y left, z up) from its quaternion.

    The yaw of the horizontal forward direction ``x_h + R(-90°) y_h`` (the x
    axis and the left axis turned back to forward, both projected on the
    ground), so a segment pitched far forward (bent over) still has a
    heading. For a pure yaw rotation this is
    ``atan2(2(xy + wz), 1 - 2(y² + z²))``. NaN for a non-finite or zero
    quaternion.
    """
    quaternion = np.asarray(q, dtype=float)
    if quaternion.shape != (4,):
        raise ValueError(f"q: expected shape (4,), got {quaternion.shape}")
    w, x, y, z = quaternion.tolist()
    norm2 = w * w + x * x + y * y + z * z
    if not math.isfinite(norm2) or norm2 < 1e-18:
        return float("nan")
    scale = 2.0 / norm2
    forward_x = 1.0 - scale * (y * y + z * z)
    forward_y = scale * (x * y + w * z)
    left_x = scale * (x * y - w * z)
    left_y = 1.0 - scale * (x * x + z * z)
    return math.atan2(forward_y - left_x, forward_x + left_y)


@dataclass(frozen=True)
class HeadingConfig:
    """Weights and thresholds of ``HeadingEstimator`` (see its docstring).

    Attributes:
        time_constant_s: Low-pass time constant of the heading, in s.
        travel_speed_min_mps: Speed above which the travel direction counts, in m/s.
        travel_speed_full_mps: Speed at which it has its full weight, in m/s.
        hands_width_min_m: Hand separation below which the hands say nothing, in m.
        head_offset_min_m: Head-pelvis horizontal offset below which it says nothing, in m.
        travel_weight: Weight of the travel direction.
        hands_weight: Weight of the hands' left-right axis.
        head_offset_weight: Weight of the head's offset from the pelvis.
        head_orientation_weight: Weight of the head quaternion's heading.
    """

    time_constant_s: float = 0.2
    travel_speed_min_mps: float = 0.2
    travel_speed_full_mps: float = 0.5
    hands_width_min_m: float = 0.15
    head_offset_min_m: float = 0.04
    travel_weight: float = 1.0
    hands_weight: float = 0.3
    head_offset_weight: float = 0.2
    head_orientation_weight: float = 0.5


def _unit(x: float, y: float) -> tuple[float, float, float]:
    """Unit vector and norm of a horizontal vector; zeros for a null or non-finite one."""
    norm = math.hypot(x, y)
    if not math.isfinite(norm) or norm < 1e-12:
        return 0.0, 0.0, 0.0
    return x / norm, y / norm, norm


class HeadingEstimator:
    """Causal heading of the operator (rad about z) from the tracked parts.

    With a finite pelvis quaternion its heading is used. Without one the
    heading is a weighted blend of unit vectors: the horizontal travel
    direction of the pelvis (weight ramping up between
    ``travel_speed_min_mps`` and ``travel_speed_full_mps``; walking
    backwards, i.e. against the current heading, is recognized), the normal
    of the left-right hand axis, the head's horizontal offset from the
    pelvis (an HMD sits in front of the waist) and the head quaternion's
    heading. Either way the result is low-passed on the unit circle with
    ``time_constant_s`` and held when nothing informs it.

    Args:
        config: Weights and thresholds.
        initial_heading: Heading before the first informative sample, in rad.
    """

    def __init__(self, config: HeadingConfig | None = None, initial_heading: float = 0.0) -> None:
        if not math.isfinite(initial_heading):
            raise ValueError(
                f"initial_heading: expected a finite angle in rad, got {initial_heading}"
            )
        self.config = config or HeadingConfig()
        self._direction = (math.cos(initial_heading), math.sin(initial_heading))
        self._time = -math.inf
        self._pelvis: tuple[float, float] | None = None
        self._velocity = (0.0, 0.0)
        self._started = False
        self._informed = False

    @property
    def heading(self) -> float:
        """Current heading, in rad (-π, π]."""
        return math.atan2(self._direction[1], self._direction[0])

    def update(
        self,
        time_s: float,
        positions: np.ndarray,
        orientations: np.ndarray | None = None,
        velocity: np.ndarray | None = None,
    ) -> float:
        """Fold in one frame and return the heading, in rad.

        Args:
            time_s: Frame time, in s.
            positions: ``(4, 3)`` positions of ``TRACKED_PARTS``, in m.
            orientations: ``(4, 4)`` quaternions (w, x, y, z; part frame to
                world) of ``TRACKED_PARTS`` or ``None``.
            velocity: ``(3,)`` CoM velocity (e.g. ``ComEstimate.velocity``),
                world frame, in m/s; estimated here from the pelvis when ``None``.

        Returns:
            The heading after this frame.

        Raises:
            ValueError: When ``positions`` is not ``(4, 3)``, ``orientations``
                not ``(4, 4)`` or ``velocity`` not ``(3,)``.
        """
        config = self.config
        array = np.asarray(positions, dtype=float)
        if array.shape != (4, 3):
            raise ValueError(f"positions: expected shape (4, 3), got {array.shape}")
        quaternions = None if orientations is None else np.asarray(orientations, dtype=float)
        if quaternions is not None and quaternions.shape != (4, 4):
            raise ValueError(f"orientations: expected shape (4, 4), got {quaternions.shape}")
        if velocity is not None and np.shape(velocity) != (3,):
            raise ValueError(f"velocity: expected shape (3,), got {np.shape(velocity)}")
        time_s = float(time_s)
        if not math.isfinite(time_s) or time_s <= self._time:
            return self.heading
        dt = time_s - self._time if self._started else 0.0
        rows = array.tolist()
        pelvis = (rows[PELVIS][0], rows[PELVIS][1])
        pelvis_finite = math.isfinite(pelvis[0]) and math.isfinite(pelvis[1])
        if velocity is not None:
            planar = np.asarray(velocity, dtype=float).tolist()
            travel_x, travel_y = float(planar[0]), float(planar[1])
        else:
            if self._started and dt > 0 and pelvis_finite and self._pelvis is not None:
                smoothing = min(1.0, dt / 0.1)
                vx = (pelvis[0] - self._pelvis[0]) / dt
                vy = (pelvis[1] - self._pelvis[1]) / dt
                self._velocity = (
                    self._velocity[0] + smoothing * (vx - self._velocity[0]),
                    self._velocity[1] + smoothing * (vy - self._velocity[1]),
                )
            travel_x, travel_y = self._velocity
        if pelvis_finite:
            self._pelvis = pelvis
        self._time = time_s
        self._started = True

        target_x = target_y = 0.0
        pelvis_heading = math.nan
        if quaternions is not None:
            pelvis_heading = heading_from_quaternion(quaternions[PELVIS])
        if math.isfinite(pelvis_heading):
            target_x, target_y = math.cos(pelvis_heading), math.sin(pelvis_heading)
        else:
            ux, uy, speed = _unit(travel_x, travel_y)
            if speed > config.travel_speed_min_mps:
                span = max(config.travel_speed_full_mps - config.travel_speed_min_mps, 1e-9)
                weight = config.travel_weight * min(
                    1.0, (speed - config.travel_speed_min_mps) / span
                )
                if ux * self._direction[0] + uy * self._direction[1] < -0.5:
                    ux, uy = -ux, -uy
                target_x += weight * ux
                target_y += weight * uy
            left, right = rows[LEFT_HAND], rows[RIGHT_HAND]
            lx, ly, width = _unit(left[0] - right[0], left[1] - right[1])
            if width > config.hands_width_min_m:
                weight = config.hands_weight * min(1.0, width / config.hands_width_min_m - 1.0)
                target_x += weight * ly
                target_y -= weight * lx
            head = rows[HEAD]
            ox, oy, distance = _unit(head[0] - pelvis[0], head[1] - pelvis[1])
            if distance > config.head_offset_min_m:
                target_x += config.head_offset_weight * ox
                target_y += config.head_offset_weight * oy
            if quaternions is not None:
                head_heading = heading_from_quaternion(quaternions[HEAD])
                if math.isfinite(head_heading):
                    target_x += config.head_orientation_weight * math.cos(head_heading)
                    target_y += config.head_orientation_weight * math.sin(head_heading)
        goal_x, goal_y, strength = _unit(target_x, target_y)
        if strength < 1e-6:
            return self.heading
        if not self._informed:
            self._direction = (goal_x, goal_y)
            self._informed = True
            return self.heading
        blend = min(1.0, dt / max(config.time_constant_s, 1e-9))
        mixed_x = self._direction[0] + blend * (goal_x - self._direction[0])
        mixed_y = self._direction[1] + blend * (goal_y - self._direction[1])
        unit_x, unit_y, norm = _unit(mixed_x, mixed_y)
        self._direction = (unit_x, unit_y) if norm > 1e-9 else (goal_x, goal_y)
        return self.heading
