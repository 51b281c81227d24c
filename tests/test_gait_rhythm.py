"""The ``rhythm`` landing rule: steps timed by the trunk's bob, feet chosen by its sway."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_gait import FakePlanner, step_ahead

from footfall.client.gait import LEFT, RIGHT, Gait, GaitConfig

DT = 0.01
PERIOD = 0.55  # s per step
SPEED = 1.2  # m/s


def walker(ticks: int, noisy_zmp: bool, sway_sign: float = 1.0, seed: int = 0,
           sway_bias: float = 0.0, sway_mps: float = 0.12, sway_lead_s: float = 0.0,
           low_lag_s: float = 0.0, surge_mps: float = 0.0):
    """Tracked-waist states of a walker: bobbing, swaying, with a ZMP noisy or quiet.

    The waist is lowest at t = 0.3 + k * PERIOD (the heel strikes); it sways
    toward the left foot (+y) after the strikes k = 0, 2, 4, ... when
    ``sway_sign`` is +1. As a pendulum's, the sideways velocity is largest at
    the strikes and zero at mid-stance; ``sway_lead_s`` moves the sway that
    much earlier, so that it reverses soon after each strike (a fast walk).
    ``low_lag_s`` moves the waist's low that much after each strike (a long
    double support); ``surge_mps`` makes the forward speed peak at the strikes.
    """
    rng = np.random.default_rng(seed)
    for tick in range(ticks):
        t = tick * DT
        phase = 2.0 * math.pi * (t - 0.3) / PERIOD
        z = 0.95 - 0.02 * math.cos(phase - 2.0 * math.pi * low_lag_s / PERIOD)
        sway_phase = 0.5 * phase + math.pi * sway_lead_s / PERIOD
        lateral_velocity = sway_sign * sway_mps * math.cos(sway_phase) + sway_bias
        com = np.array([SPEED * t, 0.0, z])
        velocity = np.array([SPEED + surge_mps * math.cos(phase), lateral_velocity, 0.0])
        if noisy_zmp:  # a trunk's ZMP: never still
            zmp = com[:2] + rng.normal(0.0, 0.3, 2)
        else:  # a pendulum's ZMP: still on the stance foot, crossing at each heel strike
            strikes = max(math.floor((t - 0.3) / PERIOD) + 1, 0)
            zmp = np.array([SPEED * (0.3 + PERIOD * strikes), 0.0])
        yield t, com, velocity, zmp


def landings(gait: Gait, ticks: int, **kwargs) -> list[tuple[float, int]]:
    landed = []
    for t, com, velocity, zmp in walker(ticks, **kwargs):
        state = gait.update(t, com, velocity, zmp, 0.0)
        if state.landed:
            landed.append((t, state.stance_foot))
    return landed


def gait(rule: str = "rhythm") -> Gait:
    planner = FakePlanner(step_ahead(length=0.6, duration=0.3))
    return Gait(GaitConfig(landing_rule=rule), planner)


def test_a_noisy_trunk_zmp_lands_the_feet_on_the_bobs_heel_strikes():
    landed = landings(gait(), 500, noisy_zmp=True)
    strikes = 0.3 + PERIOD * np.arange(20)
    later = [t for t, _ in landed if t > 1.5]  # once the rhythm shows
    assert len(later) >= 4
    for t in later:
        assert np.min(np.abs(strikes - t)) <= 0.03
    gaps = np.diff(later)
    assert gaps == pytest.approx(np.full(len(gaps), PERIOD), abs=0.03)


@pytest.mark.parametrize("surge_mps", [0.0, 0.08])
def test_a_late_waist_low_with_a_surging_trunk_still_lands_on_the_heel_strikes(surge_mps):
    """The forward speed's peaks time the strikes; without them the late lows do."""
    landed = landings(gait(), 500, noisy_zmp=True, low_lag_s=0.12, surge_mps=surge_mps)
    strikes = 0.3 + (0.0 if surge_mps else 0.12) + PERIOD * np.arange(20)
    later = [t for t, _ in landed if t > 1.5]
    assert len(later) >= 4
    for t in later:
        assert np.min(np.abs(strikes - t)) <= 0.03


def test_the_transfer_rule_cannot_time_a_noisy_zmp():
    strikes = 0.3 + PERIOD * np.arange(20)
    transfer = [t for t, _ in landings(gait("transfer"), 500, noisy_zmp=True) if t > 1.5]
    assert max(np.min(np.abs(strikes - t)) for t in transfer) > 0.05


def test_a_quiet_zmp_keeps_the_transfer_timing():
    assert landings(gait("rhythm"), 400, noisy_zmp=False) == landings(
        gait("transfer"), 400, noisy_zmp=False
    )


@pytest.mark.parametrize("sway_sign", [1.0, -1.0])
def test_the_sway_puts_the_landing_foot_on_the_operators_side(sway_sign):
    landed = landings(gait(), 500, noisy_zmp=True, sway_sign=sway_sign)
    later = [(t, foot) for t, foot in landed if t > 2.0]
    assert len(later) >= 3
    for t, foot in later:
        k = round((t - 0.3) / PERIOD)
        # after strike k the waist sways toward the left (+y) when sway_sign * (-1)^k > 0
        toward_left = sway_sign * (1 if k % 2 == 0 else -1) > 0
        assert foot == (LEFT if toward_left else RIGHT), (t, foot)


def test_the_sway_is_read_at_the_heel_strike_not_at_the_lift_off():
    """A fast walk's sideways velocity reverses between the strike and the lift-off.

    ``pymo_figure8_walk`` (about 2 m/s): read at each lift-off, the sway named
    the foot that had just landed, every other step a wasted re-sync.
    """
    landed = landings(gait(), 500, noisy_zmp=True, sway_mps=0.3, sway_lead_s=0.22)
    later = [(t, foot) for t, foot in landed if t > 2.0]
    assert len(later) >= 3
    for t, foot in later:
        k = round((t - 0.3) / PERIOD)
        assert foot == (LEFT if k % 2 == 0 else RIGHT), (t, foot)
    feet = [foot for _, foot in later]
    assert all(a != b for a, b in zip(feet, feet[1:], strict=False))


def turning_walker(ticks: int, turn_rad_s: float = 1.5, heading_time_constant_s: float = 0.2):
    """A walker on a circle whose heading comes through a first-order low-pass, as the avatar's.

    In a steady turn that heading lags the path by ``turn_rad_s`` times the time
    constant (0.3 rad), so the walking speed itself shows as 0.35 m/s of sideways
    velocity in it, three times the sway (0.12 m/s toward the stance foot after
    each strike, as in ``walker``).
    """
    rng = np.random.default_rng(0)
    radius = SPEED / turn_rad_s
    heading = 0.0
    keep = math.exp(-DT / heading_time_constant_s)
    for tick in range(ticks):
        t = tick * DT
        path = turn_rad_s * t
        heading = keep * heading + (1.0 - keep) * path
        phase = 2.0 * math.pi * (t - 0.3) / PERIOD
        forward = np.array([math.cos(path), math.sin(path), 0.0])
        left = np.array([-math.sin(path), math.cos(path), 0.0])
        com = np.array([radius * math.sin(path), radius * (1.0 - math.cos(path)), 0.0])
        com[2] = 0.95 - 0.02 * math.cos(phase)
        velocity = SPEED * forward + 0.12 * math.cos(0.5 * phase) * left
        yield t, com, velocity, com[:2] + rng.normal(0.0, 0.3, 2), heading


@pytest.mark.parametrize("heading_lag_s", [0.2, 0.0])
def test_a_lagging_heading_in_a_turn_does_not_read_the_speed_as_sway(heading_lag_s):
    """D29: the sway is read in the heading advanced by its rate times its lag.

    ``pymo_figure8_walk`` (1.9 m/s in tight loops) re-synced onto the wrong foot in
    every loop, and back after it: sways of up to 1.3 m/s, the speed seen sideways.
    """
    planner = FakePlanner(step_ahead(length=0.6, duration=0.3))
    turning = Gait(GaitConfig(landing_rule="rhythm", heading_lag_s=heading_lag_s), planner)
    feet = []
    for t, com, velocity, zmp, heading in turning_walker(600):
        state = turning.update(t, com, velocity, zmp, heading)
        if state.landed and t > 2.0:
            k = round((t - 0.3) / PERIOD)
            feet.append((state.stance_foot, LEFT if k % 2 == 0 else RIGHT))
    assert len(feet) >= 5
    on_the_operators_side = [foot == expected for foot, expected in feet]
    assert all(on_the_operators_side) == (heading_lag_s > 0.0), feet


def test_the_planner_gets_the_step_period_only_while_the_trunk_times_the_steps():
    noisy = gait()
    for t, com, velocity, zmp in walker(500, noisy_zmp=True):
        noisy.update(t, com, velocity, zmp, 0.0)
    periods = [i.step_period_s for i in noisy.planner.inputs if math.isfinite(i.step_period_s)]
    assert periods and np.median(periods) == pytest.approx(PERIOD, abs=0.03)
    quiet = gait()
    for t, com, velocity, zmp in walker(500, noisy_zmp=False):
        quiet.update(t, com, velocity, zmp, 0.0)
    assert all(math.isnan(i.step_period_s) for i in quiet.planner.inputs)


def test_a_sway_biased_by_a_turn_cannot_keep_lifting_one_foot():
    """In a tight turn the sideways velocity keeps one sign; at most one re-sync in a row.

    ``pymo_figure8_walk`` stepped its left foot ten times running in a loop,
    the right foot planted, until the waist was 3.4 m ahead of the feet.
    """
    landed = [foot for t, foot in landings(gait(), 800, noisy_zmp=True, sway_bias=0.3)
              if t > 1.5]
    assert len(landed) >= 8
    assert not any(a == b == c for a, b, c in zip(landed, landed[1:], landed[2:], strict=False))
    assert min(landed.count(LEFT), landed.count(RIGHT)) >= len(landed) // 3
