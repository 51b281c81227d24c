"""Tracking motions made in the tests themselves (not a test module)."""

from __future__ import annotations

import math

import numpy as np

from footfall.client.tracking import TrackingFrame


def trunk_bend(seconds: float = 6.0, rate_hz: float = 100.0) -> list[TrackingFrame]:
    """An operator bends over planted feet and straightens again (no step).

    The pelvis goes 0.16 m back while the head goes 0.44 m forward and the
    hands reach down in front: the waist leaves the soles, the upper body's
    CoM stays over them.
    """
    sequence = []
    for tick in range(int(seconds * rate_hz)):
        time_s = tick / rate_hz
        if time_s < 1.0:
            depth = 0.0
        elif time_s < 2.0:
            depth = 0.5 - 0.5 * math.cos(math.pi * (time_s - 1.0))
        elif time_s < 3.5:
            depth = 1.0
        elif time_s < 4.5:
            depth = 0.5 + 0.5 * math.cos(math.pi * (time_s - 3.5))
        else:
            depth = 0.0
        head = [0.44 * depth, 0.0, 1.62 - 0.40 * depth]
        left_hand = [0.05 + 0.30 * depth, 0.2, 0.95 - 0.30 * depth]
        right_hand = [left_hand[0], -0.2, left_hand[2]]
        pelvis = [-0.16 * depth, 0.0, 0.95 - 0.05 * depth]
        sequence.append(TrackingFrame(
            time_s, np.array([head, left_hand, right_hand, pelvis]),
            np.full((4, 4), np.nan), np.full((4, 3), np.nan),
        ))
    return sequence
