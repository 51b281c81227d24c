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

from client.body.kinematics import Kinematics, KinematicState
from client.body.rotations import rotation_vector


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

    def _errors(
        self,
        state: KinematicState,
        positions: list[PositionTask],
        orientations: list[OrientationTask],
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Stacked weighted residual, Jacobian, and unweighted error norms per task."""
        kinematics = self.kinematics
        rows: list[np.ndarray] = []
        jacobian_rows: list[np.ndarray] = []
        norms: list[float] = []
        if positions:
            segments = np.array([task.segment for task in positions])
            local = np.array([task.local_point for task in positions], dtype=float)
            targets = np.array([task.target for task in positions], dtype=float)
            weights = np.array([task.weight for task in positions], dtype=float)
            world = kinematics.points(state, segments, local)
            residual = targets - world
            jacobian, _ = self.jacobians(state, segments, world)
            rows.append((residual * weights[:, None]).reshape(-1))
            jacobian_rows.append((jacobian * weights[:, None, None]).reshape(-1, jacobian.shape[2]))
            norms.extend((np.linalg.norm(residual, axis=1) * weights).tolist())
        if orientations:
            segments = np.array([task.segment for task in orientations])
            targets = np.array([task.target for task in orientations], dtype=float)
            weights = np.array([task.weight for task in orientations], dtype=float)
            current = state.rotations[segments]
            residual = rotation_vector(targets @ np.swapaxes(current, 1, 2))
            _, jacobian = self.jacobians(state, segments, state.positions[segments])
            rows.append((residual * weights[:, None]).reshape(-1))
            jacobian_rows.append((jacobian * weights[:, None, None]).reshape(-1, jacobian.shape[2]))
            norms.extend((np.linalg.norm(residual, axis=1) * weights).tolist())
        residual_all = np.concatenate(rows) if rows else np.zeros(0)
        jacobian_all = (
            np.concatenate(jacobian_rows)
            if jacobian_rows
            else np.zeros((0, kinematics.model.n_dofs))
        )
        return residual_all, jacobian_all, np.array(norms), residual_all

    def solve(
        self,
        q0: np.ndarray,
        positions: list[PositionTask],
        orientations: list[OrientationTask] | None = None,
        posture: np.ndarray | None = None,
    ) -> DlsResult:
        """Iterate from ``q0`` (the warm start) toward the tasks.

        Args:
            q0: ``(J,)`` start coordinates (clipped to the limits first).
            positions: Position tasks.
            orientations: Orientation tasks.
            posture: ``(J,)`` posture the solution is pulled to (default ``q0``).

        Returns:
            The result; ``q`` is always within the joint limits.
        """
        model = self.kinematics.model
        settings = self.settings
        orientations = orientations or []
        q = model.clip(np.asarray(q0, dtype=float))
        if q.shape != (model.n_dofs,):
            raise ValueError(f"q0: expected shape ({model.n_dofs},), got {q.shape}")
        reference = q.copy() if posture is None else np.asarray(posture, dtype=float)
        regularization = settings.damping**2 + settings.posture_weight**2
        state = self.kinematics.forward(q)
        residual, jacobian, norms, _ = self._errors(state, positions, orientations)
        iterations = 0
        locked = ~self.free
        for iterations in range(1, settings.max_iterations + 1):  # noqa: B007
            if norms.size == 0 or norms.max() <= settings.tolerance:
                iterations -= 1
                break
            for _ in range(3):
                active = ~locked
                jacobian_active = jacobian[:, active]
                hessian = jacobian_active.T @ jacobian_active
                hessian[np.diag_indices_from(hessian)] += regularization
                gradient = jacobian_active.T @ residual + settings.posture_weight**2 * (
                    reference[active] - q[active]
                )
                step = np.zeros_like(q)
                step[active] = np.linalg.solve(hessian, gradient)
                largest = np.abs(step).max()
                if largest > settings.max_step:
                    step *= settings.max_step / largest
                proposal = q + step
                blocked = ((proposal < model.lower) | (proposal > model.upper)) & active
                if not blocked.any():
                    break
                locked = locked | blocked
            q = model.clip(q + step)
            state = self.kinematics.forward(q)
            residual, jacobian, norms, _ = self._errors(state, positions, orientations)
            # Unlock coordinates whose limit no longer binds (the error may have moved).
            locked = ~self.free
        max_error = float(norms.max()) if norms.size else 0.0
        return DlsResult(
            q=q,
            state=state,
            iterations=iterations,
            converged=max_error <= settings.tolerance,
            max_error=max_error,
        )
