from typing import Any

def forward(
    q: Any,
    parents: Any,
    slot_dof: Any,
    slot_axis: Any,
    slot_sign: Any,
    joint_offsets: Any,
    rotations_out: Any,
    positions_out: Any,
    first_out: Any,
    first_two_out: Any,
) -> None: ...
def quaternions_about_heading(rotation: Any, yaw: float, out: Any) -> None: ...
