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


def add_height_argument(parser: argparse.ArgumentParser, auto_help: str) -> None:
    """``--height M|auto`` (reconstruct, eval and client); ``auto_help`` says when it measures."""
    parser.add_argument(
        "--height",
        type=height_or_auto,
        default=1.75,
        metavar="M|auto",
        help="user height in m (default 1.75; it scales the body, soles and reach), or auto: "
        "measured from the tracked waist height and waist-to-head distance while upright, "
        f"the trunk fitted to the latter ({auto_help})",
    )
