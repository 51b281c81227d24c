"""Damped least-squares inverse kinematics with joint limits, warm-started.

The general solver of the body: weighted position and orientation tasks on
any segments, a posture term, joint limits enforced by clipping each step and
locking the coordinates that a step pushes against their limit (an active
set). Each iteration solves

    (J^T W J + (lambda^2 + mu^2) I) dq = J^T W e + mu^2 (q_posture - q)

with J the task Jacobian from the joint axes (``a x (p - o)`` for a point
``p`` turned about axis ``a`` through ``o``, ``a`` for an orientation), W the
task weights, lambda the damping and mu the posture weight. Units: m for
position errors, rad for orientation errors (``log(R_target R^T)`` in the
world frame).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from footfall.client.body.kinematics import Kinematics, KinematicState
from footfall.client.body.rotations import rotation_vector


@dataclass(frozen=True)
class PositionTask:
    """Bring a point fixed in a segment to a world target.

    Attributes:
        segment: Segment index.
        local_point: ``(3,)`` point in the segment frame, m.
        target: ``(3,)`` world target, m.
        weight: Weight of the task (relative, per m).
    """

    segment: int
    local_point: np.ndarray
    target: np.ndarray
    weight: float = 1.0


@dataclass(frozen=True)
class OrientationTask:
    """Turn a segment to a world orientation.

    Attributes:
        segment: Segment index.
        target: ``(3, 3)`` target segment-to-world rotation.
        weight: Weight of the task (relative, per rad).
    """

    segment: int
    target: np.ndarray
    weight: float = 1.0


@dataclass(frozen=True)
class DlsSettings:
    """Settings of the damped least-squares solver.

    Attributes:
        damping: lambda, in units of the weighted task error.
        posture_weight: mu, pull toward the posture (and away from large steps).
        max_iterations: Iteration cap.
        tolerance: Stop when every weighted task error is below this.
        max_step: Largest change of any coordinate in one iteration (rad or m).
    """

    damping: float = 3e-2
    posture_weight: float = 0.0
    max_iterations: int = 30
    tolerance: float = 1e-4
    max_step: float = 0.5

    def __post_init__(self) -> None:
        for name in ("damping", "posture_weight", "tolerance", "max_step"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0.0:
                raise ValueError(f"{name}: expected a finite value >= 0, got {value!r}")
        if self.max_iterations < 1:
            raise ValueError(f"max_iterations: expected >= 1, got {self.max_iterations!r}")


@dataclass(frozen=True)
class DlsResult:
    """Outcome of one solve.

    Attributes:
        q: ``(J,)`` coordinates, within the joint limits.
        state: Kinematic state at ``q``.
        iterations: Iterations run.
        converged: Whether every task met the tolerance.
        max_error: Largest weighted task error at ``q``.
    """

    q: np.ndarray
    state: KinematicState
    iterations: int
    converged: bool
    max_error: float


class DlsSolver:
    """Damped least-squares IK over a model's coordinates.

    Args:
        kinematics: Forward kinematics of the model.
        free: ``(J,)`` bool, which coordinates the solver may move (default all).
        settings: Solver settings.
    """

    def __init__(
        self,
        kinematics: Kinematics,
        free: np.ndarray | None = None,
        settings: DlsSettings | None = None,
    ) -> None:
        model = kinematics.model
        self.kinematics = kinematics
        self.settings = settings or DlsSettings()
        n = model.n_dofs
        self.free = np.ones(n, dtype=bool) if free is None else np.asarray(free, dtype=bool)
        if self.free.shape != (n,):
            raise ValueError(f"free: expected shape ({n},), got {self.free.shape}")
        # moves[k, j]: coordinate j moves segment k (j's segment is k or an ancestor).
        moves = np.zeros((model.n_segments, n), dtype=bool)
        for k in range(model.n_segments):
            chain = k
            while chain >= 0:
                moves[k, model.dof_segment == chain] = True
                chain = int(model.parents[chain])
        moves[:, :3] = True
        self._moves = moves
        # The free coordinates in the solver's column order: translations, then the
        # rotations in the order of ``Kinematics.joint_axes``.
        rotational = kinematics.rotational_dofs
        self._free_translations = np.flatnonzero(self.free[:3])
        self._free_rotational = np.flatnonzero(self.free[rotational])
        self._columns = np.concatenate(
            [self._free_translations, rotational[self._free_rotational]]
        ).astype(int)

    def free_jacobian(
        self, state: KinematicState, segments: np.ndarray, points: np.ndarray, angular: int
    ) -> np.ndarray:
        """Stacked Jacobian ``(3 N, F)`` over the free coordinates (solver column order).

        Args:
            state: Kinematic state.
            segments: ``(N,)`` segment of each task.
            points: ``(N, 3)`` world point of each task, m.
            angular: Tasks from this index on are orientation tasks (the rest position).
        """
        _, axes, origins = self.kinematics.joint_axes(state)
        axes = axes[self._free_rotational]
        origins = origins[self._free_rotational]
        mask = self._moves[segments][:, self._columns[len(self._free_translations) :]]
        count = len(segments)
        rotation_columns = np.empty((count, axes.shape[0], 3))
        if angular > 0:
            lever = points[:angular, None, :] - origins[None, :, :]
            rotation_columns[:angular] = _cross(axes[None, :, :], lever)
        rotation_columns[angular:] = axes[None, :, :]
        rotation_columns *= mask[:, :, None]
        out = np.zeros((count, 3, len(self._columns)))
        translations = len(self._free_translations)
        out[:, :, translations:] = np.swapaxes(rotation_columns, 1, 2)
        if translations:
            out[:angular, self._free_translations, np.arange(translations)] = 1.0
        return out.reshape(3 * count, -1)

    def jacobians(
        self, state: KinematicState, segments: np.ndarray, points: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Position ``(N, 3, J)`` and orientation ``(N, 3, J)`` Jacobians of segment points.

        Args:
            state: Kinematic state.
            segments: ``(N,)`` segment indices.
            points: ``(N, 3)`` world points fixed in those segments, m.
        """
        n = self.kinematics.model.n_dofs
        dofs, axes, origins = self.kinematics.joint_axes(state)
        mask = self._moves[segments][:, dofs]  # (N, R)
        lever = points[:, None, :] - origins[None, :, :]
        linear = np.cross(axes[None, :, :], lever) * mask[:, :, None]
        angular = axes[None, :, :] * mask[:, :, None]
        position = np.zeros((len(segments), 3, n))
        orientation = np.zeros((len(segments), 3, n))
        position[:, :, dofs] = np.swapaxes(linear, 1, 2)
        orientation[:, :, dofs] = np.swapaxes(angular, 1, 2)
        position[:, :, :3] = np.eye(3)
        return position, orientation

    def solve(
        self,
        q0: np.ndarray,
        positions: list[PositionTask],
        orientations: list[OrientationTask] | None = None,
        posture: np.ndarray | None = None,
    ) -> DlsResult:
        """Iterate from ``q0`` (the warm start) toward the tasks.

        Stops when every weighted task error is below the tolerance, when an
        iteration improves the largest error by less than 1 % (the best this
        start reaches: an unreachable target), or at the iteration cap.

        Args:
            q0: ``(J,)`` start coordinates (clipped to the limits first).
            positions: Position tasks.
            orientations: Orientation tasks.
            posture: ``(J,)`` posture the solution is pulled to (default ``q0``),
                with ``DlsSettings.posture_weight``.

        Returns:
            The result; ``q`` is always within the joint limits.

        Raises:
            ValueError: If ``q0`` has the wrong shape.
        """
        model = self.kinematics.model
        settings = self.settings
        orientations = orientations or []
        q = np.asarray(q0, dtype=float)
        if q.shape != (model.n_dofs,):
            raise ValueError(f"q0: expected shape ({model.n_dofs},), got {q.shape}")
        q = model.clip(q)
        reference = q.copy() if posture is None else np.asarray(posture, dtype=float)
        tasks = _TaskArrays(positions, orientations)
        damping = settings.damping
        posture_gain = settings.posture_weight**2
        columns = self._columns
        lower, upper = model.lower[columns], model.upper[columns]
        state = self.kinematics.forward(q)
        residual, norms = tasks.residual(self.kinematics, state)
        cost = float(residual @ residual)
        iterations = 0
        jacobian = tasks.jacobian(self, state)
        while iterations < settings.max_iterations and (
            norms.size and float(norms.max()) > settings.tolerance
        ):
            iterations += 1
            regularization = damping**2 + posture_gain
            current = q[columns]
            locked = np.zeros(len(columns), dtype=bool)
            step = np.zeros(len(columns))
            for _ in range(4):
                active = ~locked
                jacobian_active = jacobian[:, active]
                hessian = jacobian_active.T @ jacobian_active
                hessian.flat[:: hessian.shape[0] + 1] += regularization
                gradient = jacobian_active.T @ residual + posture_gain * (
                    reference[columns][active] - current[active]
                )
                step = np.zeros(len(columns))
                step[active] = np.linalg.solve(hessian, gradient)
                largest = float(np.abs(step).max())
                if largest > settings.max_step:
                    step *= settings.max_step / largest
                proposal = current + step
                blocked = ((proposal < lower) | (proposal > upper)) & active
                if not blocked.any():
                    break
                # Coordinates pushed past a limit go to the limit and stay out of this step.
                locked = locked | blocked
            candidate = q.copy()
            candidate[columns] = np.clip(current + step, lower, upper)
            candidate_state = self.kinematics.forward(candidate)
            candidate_residual, candidate_norms = tasks.residual(self.kinematics, candidate_state)
            candidate_cost = float(candidate_residual @ candidate_residual)
            if candidate_cost < cost:
                improvement = (cost - candidate_cost) / max(cost, 1e-300)
                q, state, residual, norms, cost = (
                    candidate,
                    candidate_state,
                    candidate_residual,
                    candidate_norms,
                    candidate_cost,
                )
                damping = max(damping / 3.0, 1e-4)
                if improvement < 1e-4:
                    break  # stalled: the best this start reaches (an unreachable target)
                jacobian = tasks.jacobian(self, state)
            else:
                damping *= 4.0  # Levenberg-Marquardt: shorter, steeper step next
                if damping > 1e3:
                    break
        best_error = float(norms.max()) if norms.size else 0.0
        return DlsResult(
            q=q,
            state=state,
            iterations=iterations,
            converged=best_error <= settings.tolerance,
            max_error=best_error,
        )


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross products over the last axis (``np.cross`` without its axis handling)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


class _TaskArrays:
    """The tasks of one solve as arrays, built once."""

    def __init__(self, positions: list[PositionTask], orientations: list[OrientationTask]) -> None:
        self.position_segments = np.array([task.segment for task in positions], dtype=int)
        self.position_local = np.array(
            [task.local_point for task in positions], dtype=float
        ).reshape(-1, 3)
        self.position_targets = np.array([task.target for task in positions], dtype=float).reshape(
            -1, 3
        )
        self.position_weights = np.array([task.weight for task in positions], dtype=float)
        self.orientation_segments = np.array([task.segment for task in orientations], dtype=int)
        self.orientation_targets = np.array(
            [task.target for task in orientations], dtype=float
        ).reshape(-1, 3, 3)
        self.orientation_weights = np.array([task.weight for task in orientations], dtype=float)
        self._points = np.zeros((0, 3))
        self._row_weights = np.repeat(
            np.concatenate([self.position_weights, self.orientation_weights]), 3
        )

    def residual(
        self, kinematics: Kinematics, state: KinematicState
    ) -> tuple[np.ndarray, np.ndarray]:
        """Stacked weighted residual and the weighted error norm of each task."""
        points = kinematics.points(state, self.position_segments, self.position_local)
        self._points = points
        position = (self.position_targets - points) * self.position_weights[:, None]
        current = state.rotations[self.orientation_segments]
        orientation = rotation_vector(self.orientation_targets @ np.swapaxes(current, 1, 2))
        orientation = orientation * self.orientation_weights[:, None]
        residual = np.concatenate([position.reshape(-1), orientation.reshape(-1)])
        norms = np.concatenate(
            [np.linalg.norm(position, axis=1), np.linalg.norm(orientation, axis=1)]
        )
        return residual, norms

    def jacobian(self, solver: DlsSolver, state: KinematicState) -> np.ndarray:
        """Stacked weighted Jacobian ``(3 N, F)`` at the last residual's state."""
        segments = np.concatenate([self.position_segments, self.orientation_segments])
        points = np.concatenate([self._points, state.positions[self.orientation_segments]])
        count = len(self.position_segments)
        jacobian = solver.free_jacobian(state, segments, points, count)
        return jacobian * self._row_weights[:, None]
