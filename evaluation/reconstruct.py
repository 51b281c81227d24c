"""Run an avatar over a whole recording, offline, and measure it.

The loop behind ``footfall reconstruct``, ``footfall eval`` and ``footfall
bench client``: every frame goes through :class:`footfall.client.avatar.Avatar` in
order (the avatar stays causal), each tick is timed, and the run's metrics
are computed with ``footfall.evaluation.metrics`` (contact stability by the fixed
reference estimator).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from footfall.client.avatar import Avatar, AvatarConfig, TickTiming
from footfall.client.body import BodyPose
from footfall.client.tracking import TrackingFrame
from footfall.evaluation.metrics import Trace, compute_metrics
from footfall.state import AvatarState, Skeleton

Progress = Callable[[int, int], None]
"""Called as ``progress(done, total)`` while a run goes on."""


@dataclass(frozen=True)
class Reconstruction:
    """Everything one offline run produced.

    Attributes:
        config: The avatar configuration of the run.
        skeleton: The avatar's skeleton.
        states: One avatar state per frame.
        poses: One body pose per frame.
        timings: Stage durations of every tick.
        trace: The per-tick arrays the metrics come from.
        metrics: ``footfall.evaluation.metrics.compute_metrics`` of the run.
    """

    config: AvatarConfig
    skeleton: Skeleton
    states: list[AvatarState]
    poses: list[BodyPose]
    timings: list[TickTiming]
    trace: Trace
    metrics: dict[str, float]


def reconstruct(
    frames: Sequence[TrackingFrame],
    config: AvatarConfig,
    progress: Progress | None = None,
) -> Reconstruction:
    """Run a fresh avatar over ``frames`` and measure the run.

    Args:
        frames: Tracking frames in time order (at least one).
        config: Avatar configuration (method, body size).
        progress: Optional callback, called about every 100 frames and at the end.

    Returns:
        The states, poses, timings, trace and metrics of the run.

    Raises:
        ValueError: no frames, or frames the avatar rejects (no waist at all).
    """
    if len(frames) == 0:
        raise ValueError("frames: expected at least one tracking frame, got none")
    avatar = Avatar(config)
    states: list[AvatarState] = []
    poses: list[BodyPose] = []
    timings: list[TickTiming] = []
    tick_s = np.empty(len(frames))
    for index, frame in enumerate(frames):
        start = time.perf_counter()
        states.append(avatar.step(frame))
        tick_s[index] = time.perf_counter() - start
        timings.append(avatar.last_timing)
        if avatar.last_pose is not None:
            poses.append(avatar.last_pose)
        if progress is not None and (index % 100 == 99 or index == len(frames) - 1):
            progress(index + 1, len(frames))
    errors = np.array([pose.upper_body_error_max_m for pose in poses], dtype=float)
    trace = Trace.from_run(
        states,
        frames,
        tick_s=tick_s,
        upper_body_errors=errors,
        ground_z=config.ground_z,
        sole_length_m=avatar.gait_config.sole_length_m,
        sole_width_m=avatar.gait_config.sole_width_m,
    )
    return Reconstruction(
        config=config,
        skeleton=avatar.skeleton,
        states=states,
        poses=poses,
        timings=timings,
        trace=trace,
        metrics=_with_live_metrics(compute_metrics(trace), states),
    )


def _with_live_metrics(metrics: dict[str, float], states: list[AvatarState]) -> dict[str, float]:
    """The run's metrics and the share of ticks planned as the first of two steps to capture."""
    return {**metrics, "two_step_fraction": states[-1].metrics.get("two_step_fraction", math.nan)}
