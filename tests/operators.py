"""Synthetic operators with a known body, for calibration tests.

The body model itself (``build_model`` with chosen height, torso, arms and
shoulders) moves through a few seconds of upright motion by forward
kinematics: standing with a little sway, the head looking around on its neck,
the arms swinging with bent elbows, or raised into a T-pose and held. The
trackers sit on the segments at given offsets, so what calibration should find
is known exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from footfall.client.body.kinematics import Kinematics
from footfall.client.body.rotations import quaternion_from_matrix
from footfall.client.body.skeleton import SEGMENT_INDEX, BodyModel, build_model
from footfall.client.profile import TrackerOffsets
from footfall.client.tracking import HEAD, LEFT_HAND, PELVIS, RIGHT_HAND, TrackingRecording

DEG = math.pi / 180.0


@dataclass(frozen=True)
class Operator:
    """A synthetic operator and what it wore."""

    model: BodyModel
    offsets: TrackerOffsets
    recording: TrackingRecording

    @property
    def arm_length_m(self) -> float:
        index = SEGMENT_INDEX
        return float(
            self.model.joint_offsets[index["left_forearm"], 1]
            + self.model.joint_offsets[index["left_hand"], 1]
        )

    @property
    def shoulder_width_m(self) -> float:
        return float(2.0 * self.model.joint_offsets[SEGMENT_INDEX["left_upper_arm"], 1])


def make_operator(
    height_m: float,
    *,
    arm_scale: float = 1.0,
    torso_scale: float = 1.0,
    offsets: TrackerOffsets | None = None,
    pose: str = "auto",
    duration_s: float = 3.0,
    rate_hz: float = 100.0,
    seed: int = 0,
) -> Operator:
    """An operator of ``height_m`` (arms and torso scaled from the table) moving upright.

    ``pose="auto"``: arms swinging from hanging with the elbows bending
    10-70 degrees; ``"tpose"``: arms raised into a T-pose over the first
    second, held with the elbows 5 degrees bent, lowered over the last half
    second. Both: the head turns on the neck (yaw +-40, pitch +-20, roll +-10
    degrees) and the pelvis sways a few millimetres.
    """
    from footfall.client.body.skeleton import table_arm_length, torso_length_range

    rng = np.random.default_rng(seed)
    torso_table = sum(torso_length_range(height_m)) / 2.0  # the middle of 0.6 to 1.4 tables
    model = build_model(
        height_m,
        torso_length_m=torso_scale * torso_table,
        arm_length_m=arm_scale * table_arm_length(height_m),
    )
    offsets = offsets or TrackerOffsets()
    kinematics = Kinematics(model)
    times = np.arange(int(round(duration_s * rate_hz)) + 1) / rate_hz
    phase = rng.uniform(0.0, 2.0 * math.pi, 8)
    positions = np.zeros((len(times), 4, 3))
    orientations = np.zeros((len(times), 4, 4))
    local = offsets.local()
    segments = {
        PELVIS: SEGMENT_INDEX["pelvis"],
        HEAD: SEGMENT_INDEX["head"],
        LEFT_HAND: SEGMENT_INDEX["left_hand"],
        RIGHT_HAND: SEGMENT_INDEX["right_hand"],
    }
    rest = model.rest_pose()
    for k, t in enumerate(times):
        q = rest.copy()
        q[0] = 0.004 * math.sin(2 * math.pi * 0.3 * t + phase[0])
        q[1] = 0.003 * math.sin(2 * math.pi * 0.25 * t + phase[1])
        q[3] = 0.3 + 0.05 * math.sin(2 * math.pi * 0.2 * t)  # facing a little left of +x

        def set_angle(name: str, value: float) -> None:
            q[model.dof_index(name)] = value  # noqa: B023

        set_angle("head_rotation", 40 * DEG * math.sin(2 * math.pi * 0.35 * t + phase[2]))
        set_angle("head_flexion", 20 * DEG * math.sin(2 * math.pi * 0.55 * t + phase[3]))
        set_angle("head_lateral_bending", 10 * DEG * math.sin(2 * math.pi * 0.45 * t + phase[4]))
        for side, sign in (("left", 1.0), ("right", -1.0)):
            if pose == "tpose":
                up = min(t / 1.0, 1.0, max(0.0, (duration_s - t) / 0.5))
                up = 0.5 - 0.5 * math.cos(math.pi * up)
                abduction = -85 * DEG * (1.0 - up)
                elbow = 5 * DEG + 20 * DEG * (1.0 - up)
                flexion = 0.0
            else:
                swing = math.sin(2 * math.pi * 0.5 * t + phase[5] + (0 if sign > 0 else math.pi))
                abduction = -80 * DEG + 10 * DEG * math.sin(2 * math.pi * 0.3 * t + phase[6])
                flexion = 30 * DEG * swing + 15 * DEG
                elbow = 40 * DEG + 30 * DEG * math.sin(2 * math.pi * 0.4 * t + phase[7] * sign)
            set_angle(f"{side}_shoulder_abduction", abduction)
            set_angle(f"{side}_shoulder_flexion", flexion)
            set_angle(f"{side}_elbow_flexion", elbow)
        state = kinematics.forward(q)
        for part, segment in segments.items():
            rotation = state.rotations[segment]
            positions[k, part] = state.positions[segment] + rotation @ local[part]
            orientations[k, part] = quaternion_from_matrix(rotation)
    truth = np.full((len(times), 4, 3), np.nan)
    recording = TrackingRecording(
        times=times, positions=positions, orientations=orientations, truth=truth,
        name=f"operator-{height_m:g}",
    )
    return Operator(model, offsets, recording)
