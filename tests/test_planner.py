from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

import footfall.solver.planner as planner_module
from footfall.client.planner_bench import synthetic_walk
from footfall.solver.capture_problem import solve_batch
from footfall.solver.planner import (
    ALPHA_TABLE_COMPILED,
    VERTICAL_RANGE_COMPILED,
    PlanDetails,
    Planner,
    PlannerConfig,
    RegionFamily,
    VerticalRange,
    alpha_interval_table,
    crossover_area,
    default_regions,
    feasible_alpha_intervals,
    omega_bounds,
    region_coefficients,
    spread_candidates,
    vertical_omega_range,
)
from footfall.solver.polygons import convex_hull, halfplanes, segment_exit_fraction, sole_polygon
from footfall.solver.step_plan import PlannerInput
from footfall.solver.timing import node_times, phi_at, uniform_partition

G = 9.81
PROPERTY = settings(max_examples=25, derandomize=True, deadline=None)
CONFIG = PlannerConfig()
PLANNER = Planner(CONFIG)


def walking_state(seed: int) -> PlannerInput:
    """A single-support walking state: stance foot, CoM beside it, moving forward."""
    rng = np.random.default_rng(seed)
    heading = rng.uniform(-math.pi, math.pi)
    side = int(rng.choice([-1, 1]))
    rotation = np.array(
        [[math.cos(heading), -math.sin(heading)], [math.sin(heading), math.cos(heading)]]
    )
    foot = np.array([*rng.uniform(-1.0, 1.0, 2), rng.uniform(-0.2, 0.2)])
    offset = rotation @ np.array([rng.uniform(-0.1, 0.25), side * rng.uniform(0.0, 0.12)])
    com = np.array([*(foot[:2] + offset), foot[2] + rng.uniform(0.75, 1.0)])
    planar = rotation @ np.array([rng.uniform(0.0, 1.5), side * rng.uniform(-0.3, 0.3)])
    velocity = np.array([*planar, rng.uniform(-0.2, 0.2)])
    zmp = foot[:2] + rotation @ rng.uniform([-0.15, -0.07], [0.15, 0.07])
    return PlannerInput(
        com_position=com,
        com_velocity=velocity,
        zmp=zmp,
        support_polygon=sole_polygon(foot[:2], heading, 0.25, 0.10),
        support_centre=foot,
        heading=heading,
        swing_side=side,
    )


def standing_state() -> PlannerInput:
    foot = np.array([0.0, -0.1, 0.0])
    other = np.array([0.0, 0.1])
    support = convex_hull(np.vstack((sole_polygon(foot[:2], 0.0, 0.25, 0.1),
                                     sole_polygon(other, 0.0, 0.25, 0.1))))
    return PlannerInput(
        com_position=np.array([0.01, 0.0, 0.95]),
        com_velocity=np.array([0.02, -0.01, 0.0]),
        zmp=np.array([0.0, 0.0]),
        support_polygon=support,
        support_centre=foot,
        heading=0.0,
        swing_side=1,
    )


def replace(state: PlannerInput, **fields: object) -> PlannerInput:
    values = {name: getattr(state, name) for name in state.__dataclass_fields__}
    values.update(fields)
    return PlannerInput(**values)  # type: ignore[arg-type]


# --- the pieces of SPEC §4 -------------------------------------------------


def random_region_problem(
    seed: int, rectangle: bool = False
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    centre = rng.uniform(-0.5, 0.5, 2)
    if rectangle:
        vertices = sole_polygon(centre, rng.uniform(-3, 3), *rng.uniform(0.05, 0.6, 2))
    else:
        vertices = convex_hull(centre + rng.uniform(-0.3, 0.3, (8, 2)))
    normals, offsets = halfplanes(vertices)
    initial = rng.uniform(-0.1, 0.1, 2)
    com = initial + rng.uniform(-0.2, 0.2, 2)
    velocity = rng.normal(0.0, 0.8, 2)
    return region_coefficients(normals, offsets, initial, com, velocity)


def test_omega_bounds_match_a_row_by_row_reading() -> None:
    u, v, w = random_region_problem(4)
    for alpha in (0.1, 0.35, 0.8):
        lower, upper = 2.0, 5.0
        for k in range(u.size):
            factor = u[k] - alpha * v[k]
            if factor > 0:
                lower = max(lower, w[k] / factor)
            elif factor < 0:
                upper = min(upper, w[k] / factor)
        got = omega_bounds(u, v, w, alpha, 2.0, 5.0)
        assert (float(got[0]), float(got[1])) == pytest.approx((lower, upper))


@settings(max_examples=80, derandomize=True, deadline=None)
@given(st.integers(0, 100_000))
def test_exact_alpha_set_agrees_with_dense_sampling(seed: int) -> None:
    u, v, w = random_region_problem(seed)
    intervals = feasible_alpha_intervals(u, v, w, 2.5, 4.5)
    alphas = np.linspace(1e-4, 1 - 1e-4, 20_001)
    lower, upper = omega_bounds(u, v, w, alphas, 2.5, 4.5)
    sampled = lower <= upper
    exact = np.zeros_like(sampled)
    near_edge = np.zeros_like(sampled)
    for start, end in intervals:
        exact |= (alphas >= start) & (alphas <= end)
        near_edge |= (np.abs(alphas - start) < 1e-7) | (np.abs(alphas - end) < 1e-7)
    assert np.array_equal(sampled[~near_edge], exact[~near_edge])


def test_alpha_set_of_a_convex_region_is_one_interval() -> None:
    # α F r_f <= α p is linear in (α, 1/ω_i): the feasible set is a convex polygon in that
    # plane and its projection on α one interval; the merged union must show that
    counts = []
    for seed in range(400):
        u, v, w = random_region_problem(seed)
        counts.append(feasible_alpha_intervals(u, v, w, 2.5, 4.5).shape[0])
    assert set(counts) == {0, 1}


def test_alpha_table_is_batched_over_regions() -> None:
    problems = [random_region_problem(seed, rectangle=True) for seed in range(5)]
    u, v, w = (np.stack(parts) for parts in zip(*problems, strict=True))
    lower, upper = alpha_interval_table(u, v, w, 2.5, 4.5)
    for index, (a, b, c) in enumerate(problems):
        single_lower, single_upper = alpha_interval_table(a, b, c, 2.5, 4.5)
        np.testing.assert_allclose(lower[index], single_lower)
        np.testing.assert_allclose(upper[index], single_upper)


def _random_row_stack(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows of 1-19 regions with 1-11 rows each, with padding, v = 0 and dead rows."""
    rng = np.random.default_rng(seed)
    regions, rows = int(rng.integers(1, 20)), int(rng.integers(1, 12))
    u, v, w = (rng.normal(size=(regions, rows)) for _ in range(3))
    if seed % 3 == 0:  # a padding row (always holds) or a dead one (never holds)
        u[:, -1], v[:, -1], w[:, -1] = 0.0, 0.0, rng.choice([-1.0, 1.0])
    if seed % 5 == 0:  # the ω rows have v = 0
        v[:, 0] = 0.0
    return u, v, w


@pytest.mark.skipif(not ALPHA_TABLE_COMPILED, reason="solver/_alpha_table.c is not built")
def test_compiled_alpha_table_gives_the_numpy_answers_to_the_last_bit() -> None:
    for seed in range(300):
        u, v, w = _random_row_stack(seed)
        compiled = planner_module._alpha_table_rows(u, v, w)
        reference = planner_module._alpha_table_numpy(u, v, w)
        np.testing.assert_array_equal(compiled[0], reference[0])
        np.testing.assert_array_equal(compiled[1], reference[1])


def _assert_plans_the_same_without(monkeypatch, kernel: str, states: list[PlannerInput]) -> None:
    """A planner with ``footfall.solver.planner.<kernel>`` = None plans ``states`` like PLANNER."""
    compiled = [PLANNER.plan(state) for state in states]
    monkeypatch.setattr(planner_module, kernel, None)
    planner = Planner(CONFIG)
    for state, expected in zip(states, compiled, strict=True):
        plan = planner.plan(state)
        assert plan.status == expected.status
        np.testing.assert_array_equal(plan.landing, expected.landing)
        np.testing.assert_array_equal(plan.zmp_initial, expected.zmp_initial)
        assert plan.duration_s == expected.duration_s and plan.omega_i == expected.omega_i
        assert plan.alpha == expected.alpha and plan.region_index == expected.region_index


def test_planner_plans_the_same_on_the_numpy_alpha_table(monkeypatch) -> None:
    _assert_plans_the_same_without(monkeypatch, "_kernel", [walking_state(s) for s in range(40)])


def test_spread_candidates_fill_the_union_evenly() -> None:
    lower, upper = np.array([0.1, 0.5, 0.9]), np.array([0.2, 0.8, 0.9])
    candidates = spread_candidates(lower, upper, 9)
    assert candidates.shape == (9,)
    inside = ((candidates > 0.1) & (candidates < 0.2)) | ((candidates > 0.5) & (candidates < 0.8))
    assert np.all(inside)
    assert np.sum(candidates < 0.2) == 2  # steps of 0.0495 along the 0.4 of total length
    assert candidates[0] == pytest.approx(0.1 + 0.002) and candidates[-1] == pytest.approx(0.798)
    assert spread_candidates(np.array([0.3]), np.array([0.5]), 1).tolist() == [pytest.approx(0.4)]
    assert spread_candidates(np.array([0.3]), np.array([0.3]), 4).size == 0


@pytest.mark.parametrize(
    ("z_bar", "zd_bar", "z_f"), [(0.95, 0.0, 0.95), (0.9, 0.3, 0.95), (0.7, -0.5, 0.9)]
)
def test_vertical_omega_range_is_where_the_capture_problem_is_feasible(
    z_bar: float, zd_bar: float, z_f: float
) -> None:
    delta = uniform_partition(10)
    bounds = {"g": G, "lambda_min": G / 1.4, "lambda_max": G / 0.45}
    low, high = vertical_omega_range(delta, z_bar=z_bar, zd_bar=zd_bar, z_f=z_f, **bounds)
    omegas = np.concatenate((np.linspace(low - 0.3, low - 0.01, 5), np.linspace(low + 0.01,
                             high - 0.01, 5), np.linspace(high + 0.01, high + 0.3, 5)))
    solution = solve_batch(delta, omega_i_min=omegas, omega_i_max=omegas, z_bar=z_bar,
                           zd_bar=zd_bar, z_f=z_f, **bounds)
    assert solution.optimal.tolist() == [False] * 5 + [True] * 5 + [False] * 5


@settings(max_examples=20, derandomize=True, deadline=None)
@given(st.floats(0.5, 1.2), st.floats(-0.6, 0.6), st.floats(0.5, 1.2))
def test_vertical_omega_range_brackets_the_feasible_omegas_for_random_states(
    z_bar: float, zd_bar: float, z_f: float
) -> None:
    delta = uniform_partition(10)
    bounds = {"g": G, "lambda_min": G / 1.4, "lambda_max": G / 0.45}
    low, high = vertical_omega_range(delta, z_bar=z_bar, zd_bar=zd_bar, z_f=z_f, **bounds)
    if low > high - 0.05:
        return  # (nearly) nothing feasible: checked below only where there is room
    omegas = np.array([low - 0.02, low + 0.02, 0.5 * (low + high), high - 0.02, high + 0.02])
    solution = solve_batch(delta, omega_i_min=omegas, omega_i_max=omegas, z_bar=z_bar,
                           zd_bar=zd_bar, z_f=z_f, **bounds)
    # outside the range either b = 0 or the linear constraints (reachable φ_n) fail
    assert solution.optimal.tolist() == [False, True, True, True, False]


def _vertical_states(seed: int, count: int, h_min: float, h_max: float) -> list[tuple[float, ...]]:
    """(z̄, ż̄, z̄_f): z̄ 0.3-1.3 m, ż̄ -1..1 m/s, z̄_f at h_min, at h_max and between."""
    rng = np.random.default_rng(seed)
    states = []
    for index in range(count):
        z_f = (h_min, h_max, float(rng.uniform(h_min, h_max)))[index % 3]
        states.append((float(rng.uniform(0.3, 1.3)), float(rng.uniform(-1.0, 1.0)), z_f))
    # the ends of the ranges: standing still at the limits, the fastest rates
    states += [(z, zd, z_f) for z in (0.3, h_min, h_max, 1.3) for zd in (-1.0, 0.0, 1.0)
               for z_f in (h_min, h_max)]
    return states


@pytest.mark.skipif(not VERTICAL_RANGE_COMPILED, reason="solver/_vertical_range.c is not built")
@pytest.mark.parametrize(
    ("n", "samples"), [(CONFIG.n, 48), (2, 48), (3, 5), (6, 2), (10, 7), (17, 33), (40, 100)]
)
def test_compiled_vertical_range_gives_the_numpy_answers_to_the_last_bit(
    n: int, samples: int
) -> None:
    planner = PLANNER if (n, samples) == (CONFIG.n, 48) else None
    finder = planner._vertical if planner is not None else VerticalRange(
        uniform_partition(n), g=G, lambda_min=G / CONFIG.h_max, lambda_max=G / CONFIG.h_min,
        samples=samples,
    )
    ends = {"low inf": 0, "high -inf": 0, "finite": 0}
    for state in _vertical_states(n * 1000 + samples, 2000, CONFIG.h_min, CONFIG.h_max):
        compiled = finder(*state)
        reference = finder._call_numpy(*state)
        assert compiled == reference, state  # == on floats: the same to the last bit
        assert all(type(value) is float for value in compiled)
        ends["low inf"] += reference[0] == math.inf
        ends["high -inf"] += reference[1] == -math.inf
        ends["finite"] += math.isfinite(reference[0]) and math.isfinite(reference[1])
    assert min(ends.values()) > 0, ends  # the infinite ends are covered too


@pytest.mark.skipif(not VERTICAL_RANGE_COMPILED, reason="solver/_vertical_range.c is not built")
def test_compiled_vertical_range_rejects_bad_buffers() -> None:
    kernel = planner_module._vertical_kernel
    assert kernel is not None
    finder = PLANNER._vertical
    samples, columns = finder.samples, finder.rest.shape[1]
    state = (G, 0.9, 0.0, 0.9)
    with pytest.raises(ValueError, match=r"delta must have 80 bytes \(float64\), got 72"):
        kernel.vertical_range(samples, columns, finder.delta[:-1].copy(), finder.rest, *state)
    with pytest.raises(ValueError, match=r"rest must have \d+ bytes \(float64\), got"):
        kernel.vertical_range(samples, columns, finder.delta, finder.rest[1:].copy(), *state)
    with pytest.raises(ValueError, match="rest must have"):
        kernel.vertical_range(samples, columns, finder.delta, finder.rest.astype(np.float32),
                              *state)
    with pytest.raises(ValueError, match=r"expected samples >= 1 and 1 <= columns <= 128"):
        kernel.vertical_range(0, columns, finder.delta, finder.rest, *state)
    with pytest.raises(ValueError, match=r"expected samples >= 1 and 1 <= columns <= 128"):
        kernel.vertical_range(samples, 0, finder.delta, finder.rest, *state)


def test_planner_plans_the_same_on_the_numpy_vertical_range(monkeypatch) -> None:
    # a continuous walk: the planner's per-support caches carry over between ticks
    _assert_plans_the_same_without(monkeypatch, "_vertical_kernel", synthetic_walk(4.0))


def test_default_regions_are_nested_rectangles_on_the_swing_side() -> None:
    regions = default_regions(CONFIG)
    assert len(regions) == CONFIG.levels
    np.testing.assert_allclose(regions[0], [[-0.1, 0.04], [0.1, 0.04], [0.1, 0.14], [-0.1, 0.14]])
    largest = regions[-1]
    assert largest[:, 0].max() == pytest.approx(CONFIG.leg_length_m)
    assert largest[:, 1].max() == pytest.approx(CONFIG.lateral_reach_m)
    family = RegionFamily.from_vertices(regions)
    assert family.levels == CONFIG.levels


def test_regions_move_with_the_support_foot_and_heading() -> None:
    family = RegionFamily.from_vertices(default_regions(CONFIG))
    centre, heading = np.array([1.0, 2.0]), math.pi / 2
    normals, offsets = family.in_world(centre, heading, swing_side=1)
    # heading +y: the swing side (left) is -x; a point 0.08 m left and 0.05 m ahead
    point = centre + np.array([-0.08, 0.05])
    assert np.all(normals[0] @ point <= offsets[0])
    normals, offsets = family.in_world(centre, heading, swing_side=-1)
    assert not np.all(normals[0] @ point <= offsets[0])
    assert np.all(normals[0] @ (centre + np.array([0.08, 0.05])) <= offsets[0])


def test_for_body_scales_lengths_with_height() -> None:
    tall = PlannerConfig.for_body(2.0, method="cps-fixed")
    assert tall.method == "cps-fixed"
    assert tall.leg_length_m == pytest.approx(CONFIG.leg_length_m * 2.0 / 1.75)
    assert tall.sole_length_m == pytest.approx(0.25 * 2.0 / 1.75)
    assert tall.target_period_s == CONFIG.target_period_s
    assert PlannerConfig.for_body(1.75, levels=4).levels == 4
    with pytest.raises(ValueError, match=r"^overrides: expected PlannerConfig fields, got legs$"):
        PlannerConfig.for_body(1.75, legs=2)
    with pytest.raises(ValueError, match=r"^height_m: expected a body height in \(0\.5, 2\.5\) m"):
        PlannerConfig.for_body(3.0)


# --- the planner --------------------------------------------------------------


def simulate(details: PlanDetails, state: PlannerInput, horizon: float = 4.0) -> np.ndarray:
    """RK4 of c̈ = λ(t)(c - r(t)) + g with the planned λ(t) and r(t); returns (c, ċ) at horizon.

    s(t) inside segment j (written out here independently of footfall.solver.timing):
    √λ s + sqrt(φ(s)) = (√λ s_(j+1) + sqrt(φ_(j+1))) e^(-√λ (t - t_(j+1))).
    """
    plan, phi, grid = details.plan, details.phi, details.grid
    assert phi is not None
    lambdas = np.diff(phi) / np.diff(grid**2)
    nodes = node_times(phi, grid)
    omega_i = math.sqrt(phi[-1])
    exponent = plan.alpha / (1.0 - plan.alpha)
    initial, final = plan.zmp_initial, plan.landing[:2]
    ground = float(state.support_centre[2])

    def acceleration(t: float, position: np.ndarray, j: int) -> np.ndarray:
        root = math.sqrt(lambdas[j])
        kappa = phi[j] - lambdas[j] * grid[j] ** 2
        anchor = root * grid[j + 1] + math.sqrt(phi[j + 1])
        decayed = anchor * math.exp(-root * (t - nodes[j + 1]))
        s = (decayed**2 - kappa) / (2.0 * root * decayed)
        s_omega = math.sqrt(max(kappa + lambdas[j] * s * s, 0.0))
        weight = min(s_omega / omega_i, 1.0) ** exponent
        zmp = final + (initial - final) * weight
        contact = np.array([zmp[0], zmp[1], ground])
        return np.asarray(lambdas[j] * (position - contact) + np.array([0.0, 0.0, -G]))

    # the ZMP weight falls on the time scale 1/(exponent ω_i): resolve it finely, since
    # every integration error is amplified by the divergent mode (about e^(ω t) ~ 1e6)
    fine_until, fine_step = 20.0 / ((exponent + 1.0) * omega_i), 2e-2 / ((exponent + 1.0) * omega_i)
    position = np.array(state.com_position, dtype=float)
    velocity = np.array(state.com_velocity, dtype=float)
    for j in range(len(lambdas) - 1, -1, -1):
        start, end = nodes[j + 1], min(nodes[j], horizon)
        step = fine_step if start < fine_until else 2e-3
        steps = max(int(math.ceil((end - start) / step)), 1)
        h = (end - start) / steps
        t = start
        for _ in range(steps):
            k1v, k1a = velocity, acceleration(t, position, j)
            k2v = velocity + 0.5 * h * k1a
            k2a = acceleration(t + 0.5 * h, position + 0.5 * h * k1v, j)
            k3v = velocity + 0.5 * h * k2a
            k3a = acceleration(t + 0.5 * h, position + 0.5 * h * k2v, j)
            k4v = velocity + h * k3a
            k4a = acceleration(t + h, position + h * k3v, j)
            position = position + h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)
            velocity = velocity + h / 6.0 * (k1a + 2 * k2a + 2 * k3a + k4a)
            t += h
        if nodes[j] >= horizon:
            break
    return np.concatenate((position, velocity))


def _solved_here(plan: object) -> bool:
    """A plan whose own capture problem is solved (not one of two steps to capture)."""
    return plan.status == "feasible" and plan.steps_to_capture == 1  # type: ignore[attr-defined]


FEASIBLE_SEEDS = [seed for seed in range(200) if _solved_here(PLANNER.plan(walking_state(seed)))][
    :40
]


def test_random_walking_states_give_mostly_feasible_plans() -> None:
    statuses = [PLANNER.plan(walking_state(seed)).status for seed in range(200)]
    assert statuses.count("feasible") >= 100
    assert set(statuses) <= {"feasible", "captured", "fallback"}


@settings(max_examples=12, derandomize=True, deadline=None)
@given(st.sampled_from(FEASIBLE_SEEDS))
def test_feasible_plans_bring_the_com_to_rest_over_the_landing_point(seed: int) -> None:
    state = walking_state(seed)
    details = PLANNER.plan_details(state)
    end = simulate(details, state)
    landing = details.plan.landing
    assert np.abs(end[:2] - landing[:2]).max() < 1e-3
    assert abs(end[2] - state.support_centre[2] - details.z_f) < 1e-3
    assert np.abs(end[3:]).max() < 1e-3


@PROPERTY
@given(st.sampled_from(FEASIBLE_SEEDS))
def test_feasible_plans_land_inside_the_smallest_admissible_region(seed: int) -> None:
    state = walking_state(seed)
    plan = PLANNER.plan(state)
    family = RegionFamily.from_vertices(default_regions(CONFIG))
    normals, offsets = family.in_world(state.support_centre[:2], state.heading, state.swing_side)
    k = plan.region_index
    assert np.all(normals[k] @ plan.landing[:2] <= offsets[k] + 1e-9)
    if k > 0:
        # the region below admits no (α, ω_i) in the planner's α range
        tick = PLANNER._prepare(state)
        u, v, w = region_coefficients(normals[k - 1], offsets[k - 1] - CONFIG.region_margin_m,
                                      tick.zmp_initial, state.com_position, state.com_velocity)
        intervals = feasible_alpha_intervals(u, v, w, tick.omega_low, tick.omega_high)
        clipped = np.clip(intervals, CONFIG.alpha_min, CONFIG.alpha_max)
        assert np.all(clipped[:, 1] - clipped[:, 0] <= 0.0)


@PROPERTY
@given(st.sampled_from(FEASIBLE_SEEDS))
def test_switch_time_agrees_with_integrating_dt_equals_minus_ds_over_s_omega(seed: int) -> None:
    state = walking_state(seed)
    details = PLANNER.plan_details(state)
    plan, phi, grid = details.plan, details.phi, details.grid
    assert phi is not None
    fraction = segment_exit_fraction(state.support_polygon, plan.zmp_initial, plan.landing[:2])
    target = phi[-1] * (1.0 - fraction) ** (2.0 * (1.0 - plan.alpha) / plan.alpha)
    low, high = 0.0, 1.0  # φ(s) is increasing: bisection for φ(s_c) = target
    for _ in range(80):
        middle = 0.5 * (low + high)
        low, high = (middle, high) if phi_at(middle, phi, grid) < target else (low, middle)
    s_c = 0.5 * (low + high)
    integral = quad(lambda s: 1.0 / math.sqrt(float(phi_at(s, phi, grid))), s_c, 1.0,
                    points=list(grid[1:-1]), limit=200, epsabs=1e-12)[0]
    assert plan.duration_s == pytest.approx(integral, rel=1e-7, abs=1e-9)
    finite = details.candidate_switch_time[np.isfinite(details.candidate_switch_time)]
    assert abs(plan.duration_s - CONFIG.target_period_s) == pytest.approx(
        np.min(np.abs(finite - CONFIG.target_period_s))
    )


def test_standing_between_both_feet_is_captured() -> None:
    state = standing_state()
    plan = PLANNER.plan(state)
    assert plan.status == "captured"
    assert plan.region_index == -1
    assert math.isinf(plan.duration_s)
    assert PLANNER.capturable(state)
    normals, offsets = halfplanes(state.support_polygon)
    assert np.all(normals @ plan.landing[:2] <= offsets - CONFIG.support_margin_m + 1e-9)


def test_a_fast_com_is_not_capturable_and_steps() -> None:
    state = replace(standing_state(), com_velocity=np.array([0.9, 0.0, 0.0]))
    assert not PLANNER.capturable(state)
    assert PLANNER.plan(state).status == "feasible"


@pytest.mark.parametrize(
    "fields",
    [
        {"com_velocity": np.array([12.0, 0.0, 0.0])},  # no region is large enough
        {"com_velocity": np.array([0.5, 0.0, -4.0])},  # vertically uncapturable
        {"com_position": np.array([0.0, 0.0, -0.2])},  # CoM below the contact
    ],
)
def test_uncapturable_states_give_a_flagged_fallback_inside_the_largest_region(
    fields: dict[str, np.ndarray],
) -> None:
    state = replace(standing_state(), **fields)
    plan = PLANNER.plan(state)
    assert plan.status == "fallback"
    assert plan.region_index == CONFIG.levels - 1
    family = RegionFamily.from_vertices(default_regions(CONFIG))
    normals, offsets = family.in_world(state.support_centre[:2], 0.0, 1)
    assert np.all(normals[-1] @ plan.landing[:2] <= offsets[-1] + 1e-9)
    assert math.isfinite(plan.duration_s) and plan.duration_s > 0


def crossing_state(lateral_velocity: float, com_across_m: float = 0.02) -> PlannerInput:
    """A CoM far too fast for any area, ``com_across_m`` across the support foot, drifting on."""
    foot = np.array([0.0, -0.1, 0.0])
    return PlannerInput(
        com_position=np.array([0.0, -0.1 - com_across_m, 0.95]),
        com_velocity=np.array([6.0, lateral_velocity, 0.0]),
        zmp=foot[:2].copy(),
        support_polygon=sole_polygon(foot[:2], 0.0, 0.25, 0.10),
        support_centre=foot,
        heading=0.0,
        swing_side=1,
    )


@pytest.mark.parametrize("method", ["cps", "cps-fixed", "capture-point"])
@pytest.mark.parametrize(
    "lateral_velocity, expected_y",
    [
        (-0.3, -0.12 - 0.3 / math.sqrt(G / 0.95)),  # the capture point, 0.113 m across
        (-0.6, -0.1 - 0.15 + 0.002),  # 0.207 m across: at crossover_m (less the margin)
    ],
)
def test_a_fallback_crosses_over_the_support_foot_as_far_as_crossover_m(
    method: str, lateral_velocity: float, expected_y: float
) -> None:
    config = PlannerConfig(method=method, two_step=False)
    plan = Planner(config).plan(crossing_state(lateral_velocity))
    assert plan.status == "fallback"
    assert plan.landing[0] == pytest.approx(config.leg_length_m - config.region_margin_m)
    assert plan.landing[1] == pytest.approx(expected_y, abs=1e-12)


@pytest.mark.parametrize("method", ["cps", "capture-point"])
@pytest.mark.parametrize(
    "crossover_m, com_across_m, speed_mps",
    [
        (None, 0.02, 0.6),  # turned off
        (0.15, -0.02, 0.6),  # the CoM still on the swing side
        (0.15, 0.02, 6.1),  # slower than crossover_speed_mps (6.0 m/s ahead, 0.6 across)
    ],
)
def test_a_fallback_keeps_to_the_largest_area_otherwise(
    method: str, crossover_m: float | None, com_across_m: float, speed_mps: float
) -> None:
    config = PlannerConfig(
        method=method, crossover_m=crossover_m, crossover_speed_mps=speed_mps, two_step=False
    )
    plan = Planner(config).plan(crossing_state(-0.6, com_across_m))
    assert plan.status == "fallback"
    inner = -0.1 + config.lateral_inner_m + config.region_margin_m
    assert plan.landing[1] == pytest.approx(inner, abs=1e-12)


def test_crossover_area_widens_the_largest_area_across_the_support_centre() -> None:
    rectangle = np.array([[-0.9, 0.12], [0.9, 0.12], [0.9, 0.45], [-0.9, 0.45]])
    widened = crossover_area(rectangle, 0.15)
    normals, offsets = halfplanes(widened)
    assert widened[:, 1].min() == pytest.approx(-0.15)
    assert widened[:, 1].max() == pytest.approx(0.45)
    assert np.all(rectangle @ normals.T <= offsets + 1e-12)  # it holds R_K
    assert len(widened) == 4
    # an area already reaching that far across is kept as it is
    wide = rectangle - np.array([0.0, 0.4])
    np.testing.assert_array_equal(crossover_area(wide, 0.15), wide)
    # a triangle: the hull of it and of its copy moved across
    triangle = np.array([[0.0, 0.1], [0.5, 0.2], [0.0, 0.4]])
    hull = crossover_area(triangle, 0.05)
    expected = convex_hull(np.vstack((triangle, triangle - np.array([0.0, 0.15]))))
    np.testing.assert_allclose(hull, expected)


@pytest.mark.parametrize("value", [-0.1, float("nan"), "wide"])
def test_crossover_m_is_validated(value: object) -> None:
    with pytest.raises(ValueError, match=r"^crossover_m: expected None or a finite number >= 0"):
        PlannerConfig(crossover_m=value)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"^crossover_speed_mps: expected a finite number >= 0"):
        PlannerConfig(crossover_speed_mps=-1.0)


def test_for_body_scales_the_crossover() -> None:
    assert PlannerConfig.for_body(1.5).crossover_m == pytest.approx(0.15 * 1.5 / 1.75)
    assert PlannerConfig.for_body(1.5, crossover_m=None).crossover_m is None


finite = st.floats(-1e3, 1e3, allow_nan=False)


@settings(max_examples=30, derandomize=True, deadline=None)
@given(st.tuples(finite, finite, finite), st.tuples(finite, finite, finite),
       st.tuples(finite, finite), st.floats(-10.0, 10.0))
def test_finite_inputs_never_raise(
    com: tuple[float, float, float], velocity: tuple[float, float, float],
    zmp: tuple[float, float], heading: float,
) -> None:
    state = replace(walking_state(0), com_position=np.array(com), com_velocity=np.array(velocity),
                    zmp=np.array(zmp), heading=heading)
    plan = PLANNER.plan(state)
    assert plan.status in ("feasible", "captured", "fallback")
    assert np.all(np.isfinite(plan.landing))


def test_plans_are_equivariant_under_rotation_and_translation() -> None:
    state = walking_state(FEASIBLE_SEEDS[0])
    angle, shift = 0.7, np.array([0.3, -1.2])
    rotation = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])

    def move(xy: np.ndarray) -> np.ndarray:
        return np.asarray(xy @ rotation.T + shift)

    moved = replace(
        state,
        com_position=np.array([*move(state.com_position[:2]), state.com_position[2]]),
        com_velocity=np.array([*(rotation @ state.com_velocity[:2]), state.com_velocity[2]]),
        zmp=move(state.zmp),
        support_polygon=move(state.support_polygon),
        support_centre=np.array([*move(state.support_centre[:2]), state.support_centre[2]]),
        heading=state.heading + angle,
    )
    first, second = PLANNER.plan(state), PLANNER.plan(moved)
    assert second.status == first.status and second.region_index == first.region_index
    np.testing.assert_allclose(second.landing[:2], move(first.landing[:2]), atol=1e-6)
    assert second.duration_s == pytest.approx(first.duration_s, rel=1e-5)


# --- bad inputs -------------------------------------------------------------


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"com_position": np.array([np.nan, 0.0, 0.95])},
         "planner_input.com_position: expected finite values, got [nan, 0.0, 0.95]"),
        ({"com_velocity": np.zeros(2)},
         "planner_input.com_velocity: expected shape (3,), got (2,)"),
        ({"zmp": np.array([0.0, np.inf])},
         "planner_input.zmp: expected finite values, got [0.0, inf]"),
        ({"support_polygon": np.array([[0.0, 0.0], [0.1, 0.0], [0.2, 0.0]])},
         "planner_input.support_polygon: vertices: expected a polygon of non-zero area, "
         "got area 0 m^2"),
        ({"support_polygon": np.array([[0, 0], [0.2, 0], [0.1, 0.02], [0.2, 0.1], [0, 0.1]])},
         "planner_input.support_polygon: vertices: expected a convex polygon, got a right "
         "turn at vertex 2"),
        ({"swing_side": 0}, "planner_input.swing_side: expected +1 or -1, got 0"),
        ({"heading": math.nan}, "planner_input.heading: expected a finite angle, got nan"),
    ],
)
def test_bad_inputs_raise_value_error(fields: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError, match="^" + re.escape(message) + "$"):
        PLANNER.plan(replace(standing_state(), **fields))
    with pytest.raises(ValueError, match="^" + re.escape(message) + "$"):
        PLANNER.capturable(replace(standing_state(), **fields))


def test_non_convex_or_non_nested_regions_are_rejected() -> None:
    square = ((0.0, 0.04), (0.2, 0.04), (0.2, 0.3), (0.0, 0.3))
    dented = ((0.0, 0.04), (0.3, 0.04), (0.15, 0.1), (0.3, 0.4), (0.0, 0.4))
    message = "regions[1]: vertices: expected a convex polygon, got a right turn at vertex 2"
    with pytest.raises(ValueError, match="^" + re.escape(message) + "$"):
        Planner(PlannerConfig(regions=(square, dented)))
    bigger = ((0.0, 0.04), (0.1, 0.04), (0.1, 0.2), (0.0, 0.2))
    message = "regions[0]: expected it inside regions[1] (nested family), got a vertex outside"
    with pytest.raises(ValueError, match="^" + re.escape(message) + "$"):
        Planner(PlannerConfig(regions=(square, bigger)))


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"method": "magic"}, "method: expected one of cps, cps-fixed, capture-point, got 'magic'"),
        ({"h_min": 2.0}, "h_min: expected less than h_max=1.4, got 2.0"),
        ({"fixed_alpha": 0.5},
         "fixed_alpha: expected a value in (alpha_min, alpha_max) = (0.5, 0.98), got 0.5"),
        ({"n": 1}, "n: expected an integer >= 2, got 1"),
        ({"target_period_s": -0.5}, "target_period_s: expected a positive finite number, got -0.5"),
    ],
)
def test_bad_configurations_raise_value_error(fields: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError, match="^" + re.escape(message) + "$"):
        PlannerConfig(**fields)  # type: ignore[arg-type]


def test_raised_contacts_give_the_same_plan_lifted() -> None:
    state = walking_state(FEASIBLE_SEEDS[1])
    lift = np.array([0.0, 0.0, 0.45])  # a stair step
    raised = replace(state, com_position=state.com_position + lift,
                     support_centre=state.support_centre + lift)
    first, second = PLANNER.plan(state), PLANNER.plan(raised)
    assert second.status == first.status
    np.testing.assert_allclose(second.landing, first.landing + lift, atol=1e-9)
    assert second.duration_s == pytest.approx(first.duration_s, rel=1e-9)


@pytest.mark.parametrize("height", [0.6, 1.2])
def test_low_and_high_com_plans_settle_at_their_own_height(height: float) -> None:
    state = replace(standing_state(), com_position=np.array([0.05, -0.02, height]),
                    com_velocity=np.array([0.8, 0.15, 0.0]))
    details = PLANNER.plan_details(state)
    assert details.plan.status == "feasible"
    assert details.z_f == pytest.approx(height)
    end = simulate(details, state)
    assert np.abs(end[:2] - details.plan.landing[:2]).max() < 1e-3
    assert abs(end[2] - height) < 1e-3
    assert np.abs(end[3:]).max() < 1e-3


def test_support_cache_revalidates_a_changed_polygon() -> None:
    planner = Planner(CONFIG)
    state = standing_state()
    polygon = np.array(state.support_polygon, dtype=float)
    first = planner.plan(replace(state, support_polygon=polygon))
    again = planner.plan(replace(state, support_polygon=polygon.copy()))
    assert again.status == first.status
    np.testing.assert_array_equal(again.landing, first.landing)
    polygon[[0, 1]] = polygon[[1, 0]]  # the same array, now self-crossing
    with pytest.raises(ValueError, match=r"^planner_input\.support_polygon: vertices: "):
        planner.plan(replace(state, support_polygon=polygon))


def test_the_ipopt_reference_backend_gives_the_same_plans() -> None:
    reference = Planner(PlannerConfig(backend="casadi"))
    for seed in FEASIBLE_SEEDS[:3]:
        state = walking_state(seed)
        fast, slow = PLANNER.plan(state), reference.plan(state)
        assert (slow.status, slow.region_index) == (fast.status, fast.region_index)
        np.testing.assert_allclose(slow.landing, fast.landing, atol=1e-6)
        assert slow.duration_s == pytest.approx(fast.duration_s, rel=1e-5, abs=1e-7)


def test_step_alpha_min_floors_the_steps_and_leaves_the_captured_test() -> None:
    floored = Planner(dataclasses.replace(CONFIG, step_alpha_min=0.85))
    lowered = 0
    for seed in range(60):
        state = walking_state(seed)
        details = floored.plan_details(state)
        if details.plan.status == "feasible":
            assert details.plan.alpha >= 0.85
            assert np.all(details.candidate_alpha >= 0.85)
            lowered += PLANNER.plan(state).alpha < 0.85
    assert lowered > 0  # the default range does plan below the floor on these states
    # a standing CoM is captured with the same α as without the floor
    standing = standing_state()
    assert floored.plan(standing).status == PLANNER.plan(standing).status == "captured"
    assert floored.plan(standing).alpha == PLANNER.plan(standing).alpha
    # the fixed-α baseline keeps its α
    fixed = Planner(dataclasses.replace(CONFIG, method="cps-fixed", step_alpha_min=0.85))
    plans = [fixed.plan(walking_state(seed)) for seed in range(20)]
    assert {plan.alpha for plan in plans if plan.status == "feasible"} == {CONFIG.fixed_alpha}


@pytest.mark.parametrize("value", [0.4, 0.98, 1.0])
def test_step_alpha_min_outside_the_range_is_refused(value: float) -> None:
    with pytest.raises(ValueError, match=r"^step_alpha_min: expected a value in \[alpha_min"):
        PlannerConfig(step_alpha_min=value)


@pytest.mark.parametrize("seed", range(6))
def test_a_time_to_contact_plans_from_the_pendulums_state_at_touchdown(seed):
    """``time_to_contact_s`` plans as the same input with the state the pendulum reaches."""
    from dataclasses import replace

    from footfall.solver.zmp import pendulum_ahead

    state = walking_state(seed)
    ahead = replace(state, time_to_contact_s=0.2)
    plain = PLANNER.plan(ahead)
    r_i = plain.zmp_initial
    z_f = min(max(state.com_position[2] - state.support_centre[2], CONFIG.h_min), CONFIG.h_max)
    position, velocity = pendulum_ahead(
        state.com_position[:2], state.com_velocity[:2], r_i, math.sqrt(G / z_f), 0.2
    )
    predicted = replace(
        state,
        com_position=np.array([*position, state.com_position[2]]),
        com_velocity=np.array([*velocity, state.com_velocity[2]]),
        swing_time_left_s=0.0,  # that state is the touchdown's
    )
    expected = PLANNER.plan(predicted)
    assert plain.status == expected.status
    assert plain.landing == pytest.approx(expected.landing)
    baseline = Planner(PlannerConfig(method="capture-point"))
    assert baseline.plan(ahead).landing == pytest.approx(baseline.plan(state).landing)


def _plans_with_a_step_period(planner, seeds, status):
    """(plan, area normals, area offsets) of the walking states whose plan has ``status``."""
    from dataclasses import replace

    for seed in seeds:
        state = replace(walking_state(seed), step_period_s=0.55)
        plan = planner.plan(state)
        if plan.status == status:
            normals, offsets = planner.regions.in_world(
                state.support_centre[:2], state.heading, state.swing_side
            )
            yield seed, plan, normals, offsets


def test_a_step_period_lands_feasible_steps_inside_the_areas():
    """With the steady-gait offset the landing r_f + o, not r_f, lies in the chosen area."""
    feasible = 0
    for seed, plan, normals, offsets in _plans_with_a_step_period(PLANNER, range(12), "feasible"):
        feasible += 1
        level = plan.region_index
        assert np.all(normals[level] @ plan.landing[:2] <= offsets[level] + 1e-9), seed
    assert feasible >= 6


def test_a_fallback_with_a_step_period_lands_inside_the_largest_area():
    """The fallback's ξ + o is projected into R_K itself, not into R_K shifted by o."""
    planner = Planner(PlannerConfig(crossover_m=None, two_step=False))
    fallbacks = 0
    for seed, plan, normals, offsets in _plans_with_a_step_period(planner, range(40), "fallback"):
        fallbacks += 1
        assert np.all(normals[-1] @ plan.landing[:2] <= offsets[-1] + 1e-9), seed
    assert fallbacks >= 3


def test_a_steady_gait_landing_uses_the_walking_inner_edge():
    """``walking_lateral_inner_m`` areas hold only the plans that carry a step period."""
    from dataclasses import replace

    config = PlannerConfig(lateral_inner_m=0.12, walking_lateral_inner_m=0.04)
    planner = Planner(config)
    capture = planner.regions.in_world(np.zeros(2), 0.0, 1)[1]
    walking = planner.walking_regions.in_world(np.zeros(2), 0.0, 1)[1]
    assert not np.allclose(capture, walking)
    with pytest.raises(ValueError, match="^walking_lateral_inner_m: expected a finite value"):
        replace(config, walking_lateral_inner_m=-0.1)
    assert PlannerConfig.for_body(2.1, walking_lateral_inner_m=0.05).walking_lateral_inner_m == 0.05


# --- two steps to capture, the α nearest the capture point ---------------------


def _single_step_only(**fields: object) -> Planner:
    return Planner(PlannerConfig(two_step=False, **fields))  # type: ignore[arg-type]


def _lateral_dead_band_state(seed: int) -> PlannerInput:
    """Early single support of a narrow gait: the capture point just beside the stance line."""
    rng = np.random.default_rng(seed)
    foot = np.array([0.0, -0.05, 0.0])
    return PlannerInput(
        com_position=np.array([rng.uniform(-0.05, 0.05), -0.03, 0.92]),
        com_velocity=np.array([rng.uniform(0.9, 1.4), rng.uniform(-0.05, 0.05), 0.0]),
        zmp=foot[:2] + rng.uniform(-0.05, 0.05, 2),
        support_polygon=sole_polygon(foot[:2], 0.0, 0.25, 0.10),
        support_centre=foot,
        heading=0.0,
        swing_side=1,
        step_period_s=0.55,
        swing_time_left_s=0.2,
    )


def test_a_step_no_area_admits_is_feasible_when_the_next_step_captures() -> None:
    """Two steps to capture: the fallback's landing, and from its sole the next step plans."""
    single = _single_step_only()
    two_steps = 0
    for seed in range(60):
        state = _lateral_dead_band_state(seed)
        alone = single.plan(state)
        plan = PLANNER.plan(state)
        if alone.status != "fallback":  # a step the capture problem plans is unchanged
            assert (plan.status, plan.steps_to_capture) == (alone.status, 1)
            np.testing.assert_array_equal(plan.landing, alone.landing)
            continue
        if plan.status == "fallback":
            continue
        two_steps += 1
        assert plan.status == "feasible" and plan.steps_to_capture == 2
        np.testing.assert_array_equal(plan.landing, alone.landing)
        assert plan.duration_s == CONFIG.fallback_duration_s
        # the next step, planned on its own from the landed sole with the state the
        # pendulum reaches by the touchdown (the ZMP held at r_i), captures in one step
        from footfall.solver.zmp import pendulum_ahead

        landed = plan.landing.copy()
        landed[2] = state.support_centre[2]
        position, velocity = pendulum_ahead(
            state.com_position[:2], state.com_velocity[:2], plan.zmp_initial,
            math.sqrt(G / (state.com_position[2] - state.support_centre[2])),
            state.swing_time_left_s,
        )
        after = replace(
            state, support_polygon=sole_polygon(landed[:2], 0.0, 0.25, 0.10),
            com_position=np.array([*position, state.com_position[2]]),
            com_velocity=np.array([*velocity, state.com_velocity[2]]),
            support_centre=landed, zmp=landed[:2], swing_side=-1, step_period_s=math.nan,
        )
        following = single.plan(after)
        assert following.status in ("feasible", "captured")
    assert two_steps >= 10


def test_a_fallback_steps_toward_the_capture_point_of_its_touchdown() -> None:
    """D28: ξ when the foot lands (the pendulum carried on, the ZMP held at r_i), not now."""
    from footfall.solver.polygons import project_inside_halfplanes
    from footfall.solver.zmp import pendulum_ahead

    single = _single_step_only(crossover_m=None)
    checked = 0
    for seed in range(30):
        state = replace(_lateral_dead_band_state(seed), step_period_s=math.nan)
        plan = single.plan(state)
        if plan.status != "fallback":
            continue
        omega = math.sqrt(G / (state.com_position[2] - state.support_centre[2]))
        normals, offsets = single.regions.in_world(state.support_centre[:2], 0.0, 1)
        for left_s in (0.2, math.nan):  # unknown: the capture point of now
            position, velocity = pendulum_ahead(
                state.com_position[:2], state.com_velocity[:2], plan.zmp_initial, omega,
                0.0 if math.isnan(left_s) else left_s,
            )
            expected = project_inside_halfplanes(
                normals[-1], offsets[-1] - CONFIG.region_margin_m, position + velocity / omega
            )
            landing = single.plan(replace(state, swing_time_left_s=left_s)).landing
            assert landing[:2] == pytest.approx(expected, abs=1e-9), (seed, left_s)
        checked += 1
    assert checked >= 5


def test_two_steps_do_not_rescue_a_state_the_next_step_cannot_capture() -> None:
    state = replace(
        _lateral_dead_band_state(0), com_velocity=np.array([5.0, 0.0, 0.0]), step_period_s=math.nan
    )
    assert PLANNER.plan(state).status == "fallback"
    assert PLANNER.plan(state).steps_to_capture == 1


def test_the_capture_choice_takes_the_largest_optimal_alpha() -> None:
    planner = Planner(PlannerConfig(alpha_choice="capture"))
    chosen = 0
    for seed in FEASIBLE_SEEDS[:20]:
        details = planner.plan_details(walking_state(seed))
        if details.plan.status != "feasible":
            continue
        times = details.candidate_switch_time
        finite = np.isfinite(times)
        assert details.plan.alpha == pytest.approx(details.candidate_alpha[finite].max())
        chosen += 1
    assert chosen >= 10
    with pytest.raises(ValueError, match="^alpha_choice: expected one of period, capture"):
        PlannerConfig(alpha_choice="nearest")
