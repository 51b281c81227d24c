"""The avatar's balance options and their command-line form, shared by every command.

Kept free of numpy and the solver so that ``footfall client --help`` and the
other commands' help stay fast: ``footfall.client.gait`` and ``footfall.client.avatar`` take
their choices from here.
"""

from __future__ import annotations

import argparse

LANDING_RULES: tuple[str, ...] = ("transfer", "plan", "rhythm")
"""When a walking swing lands (``footfall.client.gait.GaitConfig.landing_rule``)."""

STANDING_COMS: tuple[str, ...] = ("upper-body", "waist")
"""What may keep a standing avatar standing (``AvatarConfig.standing_com``)."""


def add_balance_arguments(parser: argparse.ArgumentParser) -> None:
    """``--landing-rule`` and ``--standing-com`` (reconstruct, eval and client).

    ``--landing-rule plan --standing-com waist`` is the paper's configuration.
    """
    parser.add_argument(
        "--landing-rule",
        choices=LANDING_RULES,
        default="rhythm",
        help="when a walking swing lands: at the operator's next heel strike read from the "
        "waist's bob, where the ZMP cannot tell (rhythm, default; as transfer until a walking "
        "rhythm shows), when the measured ZMP starts moving to the other foot (transfer), or "
        "at the planner's contact-switch time t_c (plan, SPEC §5)",
    )
    parser.add_argument(
        "--standing-com",
        choices=STANDING_COMS,
        default="upper-body",
        help="what keeps a standing avatar standing: the tracked waist or the CoM of the "
        "avatar's upper body capturable over its soles (upper-body, default: a trunk bend "
        "over planted feet makes no step), or the waist alone (waist, the paper)",
    )


AUTO_HEIGHT = "auto"
"""``--height auto``: size the avatar from the tracked operator (``client.calibration``)."""


def height_or_auto(text: str) -> float | str:
    """``--height`` value: a height in m within (0.5, 2.5), or ``auto``."""
    if text.strip().lower() == AUTO_HEIGHT:
        return AUTO_HEIGHT
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not 0.5 < value < 2.5:
        raise argparse.ArgumentTypeError(
            f"expected a height in m within (0.5, 2.5), or {AUTO_HEIGHT!r}, got {text!r}"
        )
    return value


MAX_OFFSET_M = 0.3
"""Largest tracker offset accepted along any axis, m (a tracker further off is not on it)."""


def offset_triple(text: str) -> tuple[float, float, float]:
    """``--*-offset`` value: ``X,Y,Z`` in m, each within ``MAX_OFFSET_M``."""
    try:
        values = tuple(float(part) for part in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 3 or not all(abs(value) <= MAX_OFFSET_M for value in values):
        raise argparse.ArgumentTypeError(
            f"expected X,Y,Z in m with each within {MAX_OFFSET_M} m, got {text!r}"
        )
    return values  # type: ignore[return-value]


CALIBRATION_POSES: tuple[str, ...] = ("auto", "tpose")
"""``--calibrate``: any upright motion, or a T-pose held for a moment (``client.calibration``)."""


def add_body_arguments(parser: argparse.ArgumentParser, when: str, save: bool = True) -> None:
    """The operator's body: ``--height``, ``--calibrate``, ``--profile``, offsets, ``--mass``.

    Args:
        parser: The command's parser.
        when: When this command measures the operator (for the help).
        save: Whether the command offers ``--save-profile``.
    """
    group = parser.add_argument_group(
        "the operator's body",
        "By default the avatar is sized from the operator: height, torso, arm length and "
        "shoulder width are measured from the trackers while the operator is upright "
        f"({when}), and the head tracker's offset where the head turns enough. "
        "--height M builds a fixed body of that height instead; --profile reuses a body "
        "measured before (offset and mass flags given override the file).",
    )
    group.add_argument(
        "--height",
        type=height_or_auto,
        default=None,
        metavar="M|auto",
        help="standing height in m for a fixed body (table proportions), or auto "
        "(the default: measured, see above)",
    )
    group.add_argument(
        "--calibrate",
        choices=CALIBRATION_POSES,
        default="auto",
        help="what the measurement waits for: any upright motion (auto, default), or a "
        "T-pose, arms straight out to the sides, held for a moment (tpose)",
    )
    group.add_argument(
        "--profile",
        metavar="FILE.json",
        default=None,
        help="a body profile written by --save-profile: no measurement",
    )
    if save:
        group.add_argument(
            "--save-profile",
            metavar="FILE.json",
            default=None,
            help="write the body used (measured or given) to this file",
        )
    for name, what in (
        ("head", "head tracker from the head joint (top of the neck), head frame; "
                 "a headset is about 0.08,0,0.10"),
        ("hand", "left hand tracker from the wrist, left hand frame (x thumb, y fingers, z "
                 "back of the hand; the right hand mirrored); a controller is about "
                 "0,0.07,-0.03"),
        ("waist", "waist tracker from the mid-hip joint centre, pelvis frame; a belt "
                  "tracker at the back is about -0.10,0,0.08"),
    ):  # fmt: skip
        group.add_argument(
            f"--{name}-offset",
            type=offset_triple,
            default=None,
            metavar="X,Y,Z",
            help=f"{what}, m (default: 0,0,0 for recordings, whose columns are the joints; "
            f"the VR figure for dtrack:// and natnet:// live tracking; a negative first figure "
            f"needs the = form, --{name}-offset=-0.1,0,0)",
        )
    group.add_argument(
        "--mass", type=float, default=None, metavar="KG", help="body mass, kg (default 70)"
    )
