from typing import Any

def solve_leg(
    pelvis_position: Any,
    pelvis_rotation: Any,
    hip_offset: Any,
    thigh_length: float,
    shank_length: float,
    sole_centre_local: Any,
    sole_target: Any,
    foot_rotation: Any,
    lower: Any,
    upper: Any,
    swivel: float = 0.0,
) -> tuple[list[float], tuple[tuple[float, float, float], ...]]: ...
def arm_from_pole(
    clavicle: Any,
    shoulder: Any,
    wrist_target: Any,
    pole: Any,
    upper_arm_length: float,
    forearm_length: float,
    hand_rotation: Any,
    lower: Any,
    upper: Any,
    previous_angles: Any = None,
) -> tuple[float, list[float]]: ...
