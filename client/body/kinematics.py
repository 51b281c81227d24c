"""Vectorized forward kinematics of a ``BodyModel``: segment poses, joint axes, CoM.

World frame, SI units, z up. ``q`` is the ``(J,)`` coordinate vector of the
model (root translation in m, angles in rad). ``Kinematics.forward`` runs the
compiled twin ``client/body/_kinematics.c`` when it is built
(``KINEMATICS_COMPILED`` tells; the same C module computes
``footfall.client.body.rotations.quaternions_about_heading``), else
``Kinematics._forward_numpy``: all segments at once, level by level down the
tree, a few dozen numpy operations whatever the number of segments. The two
agree to rounding (1e-12, tests/test_kinematics.py); the compiled one skips
numpy's small-array overhead, most of the numpy twin's time.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import ModuleType

import numpy as np

from footfall.client.body.skeleton import BodyModel

_kernel: ModuleType | None
try:
    from footfall.client.body import _kinematics as _kernel
except ImportError:  # pragma: no cover - only without a compiler
    _kernel = None

KINEMATICS_COMPILED = _kernel is not None
"""True when ``Kinematics.forward`` and ``rotations.quaternions_about_heading`` run compiled."""


@dataclass(frozen=True)
class KinematicState:
    """Poses of every segment for one ``q``.

    Attributes:
        rotations: ``(S, 3, 3)`` segment-to-world rotations.
        positions: ``(S, 3)`` world positions of the segment origins (proximal joints), m.
        first_local: ``(S, 3, 3)`` each segment's rotation by its first slot alone.
        first_two_local: ``(S, 3, 3)`` by its first two slots (for the joint axes).
    """

    rotations: np.ndarray
    positions: np.ndarray
    first_local: np.ndarray
    first_two_local: np.ndarray

    def slot_frames(self, parents: np.ndarray) -> np.ndarray:
        """``(S, 3, 3, 3)`` frame each rotation slot turns about.

        ``slot_frames[k, m] @ e_axis`` is the world axis of slot ``m`` of segment
        ``k`` before its sign; ``parents`` is the model's parent array.
        """
        parent_rotations = np.empty_like(self.rotations)
        parent_rotations[0] = np.eye(3)
        parent_rotations[1:] = self.rotations[parents[1:]]
        frames = np.empty((len(parents), 3, 3, 3))
        frames[:, 0] = parent_rotations
        frames[:, 1] = parent_rotations @ self.first_local
        frames[:, 2] = parent_rotations @ self.first_two_local
        return frames


class Kinematics:
    """Forward kinematics of one model; index tables built once.

    Args:
        model: The body model.
    """

    def __init__(self, model: BodyModel) -> None:
        self.model = model
        n = model.n_segments
        self._n = n
        self._slot_index = np.where(model.slot_dof >= 0, model.slot_dof, model.n_dofs).reshape(-1)
        self._slot_sign = model.slot_sign.reshape(-1)
        axes = model.slot_axis.reshape(-1)
        rows = np.arange(axes.size)
        self._rows = rows
        self._diagonal = 4 * axes
        self._cos_a = 4 * ((axes + 1) % 3)
        self._cos_b = 4 * ((axes + 2) % 3)
        self._minus_sine = 3 * ((axes + 1) % 3) + (axes + 2) % 3
        self._plus_sine = 3 * ((axes + 2) % 3) + (axes + 1) % 3
        self._levels = model.levels
        self._level_parents = tuple(model.parents[level] for level in model.levels)
        self._level_offsets = tuple(model.joint_offsets[level] for level in model.levels)
        # DOF -> (segment, slot) for joint axes; root translations excluded.
        rotational = np.flatnonzero(model.slot_dof.reshape(-1) >= 0)
        self._rotational_dofs = model.slot_dof.reshape(-1)[rotational]
        self.rotational_dofs = self._rotational_dofs.copy()
        """Index in ``q`` of each rotational coordinate, in ``joint_axes`` order."""
        self._rotational_segment = rotational // 3
        self._rotational_slot = rotational % 3
        self._rotational_axis = axes[rotational]
        self._rotational_sign = self._slot_sign[rotational]
        self._masses = model.masses
        self._total_mass = float(model.masses.sum())
        legs = [k for k, name in enumerate(model.segment_names) if _is_leg(name)]
        self._upper_masses = model.masses.copy()
        self._upper_masses[legs] = 0.0
        self._upper_mass = float(self._upper_masses.sum())
        self._com_weights = np.stack(
            [self._masses / self._total_mass, self._upper_masses / self._upper_mass]
        )
        """``(2, S)`` segment weights of the whole-body and the upper-body CoM."""
        self._com_local = model.com_local
        self._q_buffer = np.zeros(model.n_dofs + 1)
        transforms = np.zeros((n, 4, 4))
        transforms[:, 3, 3] = 1.0
        transforms[:, :3, 3] = model.joint_offsets
        self._local_transforms = transforms
        # The compiled twin's tables: C-contiguous int64 and float64 copies.
        self._parents = np.ascontiguousarray(model.parents, dtype=np.int64)
        self._slot_dof = np.ascontiguousarray(model.slot_dof, dtype=np.int64)
        self._slot_axis = np.ascontiguousarray(model.slot_axis, dtype=np.int64)
        self._slot_sign_table = np.ascontiguousarray(model.slot_sign, dtype=float)
        self._joint_offsets = np.ascontiguousarray(model.joint_offsets, dtype=float)

    def local_rotations(self, q: np.ndarray) -> np.ndarray:
        """``(S, 3, 3, 3)`` elementary rotation of every slot (identity when empty)."""
        buffer = self._q_buffer
        buffer[:-1] = q
        angles = buffer[self._slot_index] * self._slot_sign
        cosine = np.cos(angles)
        sine = np.sin(angles)
        out = np.zeros((angles.size, 9))
        rows = self._rows
        out[rows, self._diagonal] = 1.0
        out[rows, self._cos_a] = cosine
        out[rows, self._cos_b] = cosine
        out[rows, self._minus_sine] = -sine
        out[rows, self._plus_sine] = sine
        return out.reshape(self._n, 3, 3, 3)

    def forward(self, q: np.ndarray) -> KinematicState:
        """Segment poses for coordinates ``q`` (compiled when ``KINEMATICS_COMPILED``).

        Args:
            q: ``(J,)`` coordinates: root position in m, angles in rad.

        Returns:
            The kinematic state (fresh arrays: a caller may keep it).

        Raises:
            ValueError: If ``q`` does not have shape ``(J,)``.
        """
        q = np.ascontiguousarray(q, dtype=float)
        if q.shape != (self.model.n_dofs,):
            raise ValueError(f"q: expected shape ({self.model.n_dofs},), got {q.shape}")
        if _kernel is None:
            return self._forward_numpy(q)
        n = self._n
        state = KinematicState(
            np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3, 3)), np.empty((n, 3, 3))
        )
        _kernel.forward(
            q, self._parents, self._slot_dof, self._slot_axis, self._slot_sign_table,
            self._joint_offsets,
            state.rotations, state.positions, state.first_local, state.first_two_local,
        )
        return state

    def _forward_numpy(self, q: np.ndarray) -> KinematicState:
        """The numpy twin of the compiled ``forward``, for a checked ``(J,)`` float ``q``."""
        elementary = self.local_rotations(q)
        first = elementary[:, 0]
        first_two = first @ elementary[:, 1]
        # Homogeneous transforms: child = parent @ [[R_local, joint offset], [0, 1]],
        # one gather, product and scatter per tree level.
        local = self._local_transforms
        np.matmul(first_two, elementary[:, 2], out=local[:, :3, :3])
        local[0, :3, 3] = q[:3]
        world = np.empty((self._n, 4, 4))
        world[0] = local[0]
        for level, parents in zip(self._levels, self._level_parents, strict=True):
            world[level] = world[parents] @ local[level]
        rotations = world[:, :3, :3]
        positions = world[:, :3, 3]
        return KinematicState(rotations, positions, first, first_two)

    def joint_axes(self, state: KinematicState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World axes of the rotational coordinates.

        Returns:
            ``(dofs (R,), axes (R, 3), origins (R, 3))``: the index in ``q`` of each
            rotational coordinate, its signed unit axis in the world (a positive
            increment turns the segment about it) and the point it turns about, m.
        """
        all_frames = state.slot_frames(self.model.parents)
        frames = all_frames[self._rotational_segment, self._rotational_slot]
        axes = frames[np.arange(len(frames)), :, self._rotational_axis]
        axes = axes * self._rotational_sign[:, None]
        origins = state.positions[self._rotational_segment]
        return self._rotational_dofs, axes, origins

    def points(self, state: KinematicState, segments: np.ndarray, local: np.ndarray) -> np.ndarray:
        """World positions ``(N, 3)`` of points ``local (N, 3)`` fixed in ``segments (N,)``, m."""
        return state.positions[segments] + np.einsum("nij,nj->ni", state.rotations[segments], local)

    def distal_points(self, state: KinematicState) -> np.ndarray:
        """World positions ``(S, 3)`` of every segment's distal end, m."""
        return state.positions + np.einsum("nij,nj->ni", state.rotations, self.model.distal_offsets)

    def segment_coms(self, state: KinematicState) -> np.ndarray:
        """World positions ``(S, 3)`` of the segment CoMs, m."""
        return state.positions + np.einsum("nij,nj->ni", state.rotations, self._com_local)

    def com(self, state: KinematicState) -> np.ndarray:
        """Whole-body CoM ``(3,)`` from the segment masses, world frame, m."""
        return self._masses @ self.segment_coms(state) / self._total_mass

    def coms(self, state: KinematicState) -> tuple[np.ndarray, np.ndarray]:
        """Whole-body and upper-body CoM, each ``(3,)``, world frame, m.

        The upper body is every segment but the legs (pelvis, trunk, head
        and arms: what the trackers move; about two thirds of the mass).
        """
        whole, upper = self._com_weights @ self.segment_coms(state)
        return whole, upper


def _is_leg(segment_name: str) -> bool:
    """Whether a segment belongs to a leg (thigh, shank, foot, toes)."""
    return segment_name.split("_", 1)[-1] in ("thigh", "shank", "foot", "toes")


def forward_kinematics(model: BodyModel, q: np.ndarray) -> KinematicState:
    """One-off forward kinematics (builds a ``Kinematics``; keep one for repeated use)."""
    return Kinematics(model).forward(q)
