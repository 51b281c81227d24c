from __future__ import annotations

import math

import numpy as np
import pytest

from footfall.solver.baselines import (
    METHODS,
    fixed_alpha_candidate,
    plan_capture_point,
    smallest_region_containing,
)
from footfall.solver.planner import Planner, PlannerConfig, RegionFamily, default_regions
from footfall.solver.polygons import halfplanes, sole_polygon
from footfall.solver.step_plan import PlannerInput
from footfall.solver.zmp import final_zmp

G = 9.81
FOOT = np.array([0.0, -0.1, 0.0])
SUPPORT = sole_polygon(FOOT[:2], 0.0, 0.25, 0.10)


def state(velocity: tuple[float, float, float], com: tuple[float, float, float] = (0.0, -0.1,
          0.95)) -> PlannerInput:
    return PlannerInput(
        com_position=np.array(com),
        com_velocity=np.array(velocity),
        zmp=FOOT[:2].copy(),
        support_polygon=SUPPORT,
        support_centre=FOOT,
        heading=0.0,
        swing_side=1,
    )


def test_method_names() -> None:
    assert METHODS == ("cps", "cps-fixed", "capture-point")  # the planner's; see procedural


def test_smallest_region_and_fixed_alpha_lookups() -> None:
    family = RegionFamily.from_vertices(default_regions(PlannerConfig()))
    normals, offsets = family.in_world(np.zeros(2), 0.0, 1)
    assert smallest_region_containing(normals, offsets, np.array([0.05, 0.1])) == 0
    assert smallest_region_containing(normals, offsets, np.array([0.5, 0.1])) >= 3
    assert smallest_region_containing(normals, offsets, np.array([0.0, -0.2])) == -1
    lower = np.array([[0.6, 0.9], [0.3, 0.9], [0.2, 0.2]])
    upper = np.array([[0.7, 0.95], [0.6, 0.95], [0.8, 0.2]])
    assert fixed_alpha_candidate(lower, upper, 0.5) == 1
    assert fixed_alpha_candidate(lower, upper, 0.65) == 0
    assert fixed_alpha_candidate(lower, upper, 0.85) == -1


@pytest.mark.parametrize("velocity", [(0.4, 0.3, 0.0), (0.9, 0.35, 0.0), (1.5, 0.4, 0.0)])
def test_capture_point_method_steps_to_c_plus_cdot_over_omega(
    velocity: tuple[float, float, float],
) -> None:
    planner = Planner(PlannerConfig(method="capture-point"))
    inputs = state(velocity)
    plan = planner.plan(inputs)
    omega = math.sqrt(G / 0.95)
    expected = inputs.com_position[:2] + np.array(velocity[:2]) / omega
    assert plan.status == "feasible"
    np.testing.assert_allclose(plan.landing[:2], expected, atol=1e-12)
    assert plan.alpha == 1.0 and plan.omega_i == pytest.approx(omega)
    assert plan.duration_s == PlannerConfig().target_period_s
    # the smallest region that holds the capture point
    family = RegionFamily.from_vertices(default_regions(PlannerConfig()))
    normals, offsets = family.in_world(FOOT[:2], 0.0, 1)
    k = plan.region_index
    assert np.all(normals[k] @ expected <= offsets[k])
    assert k == 0 or not np.all(normals[k - 1] @ expected <= offsets[k - 1] - 0.002)


def test_capture_point_method_is_captured_when_the_point_is_inside_the_sole() -> None:
    planner = Planner(PlannerConfig(method="capture-point"))
    plan = planner.plan(state((0.05, 0.0, 0.0)))
    assert plan.status == "captured" and plan.region_index == -1
    assert math.isinf(plan.duration_s)
    assert planner.capturable(state((0.05, 0.0, 0.0)))
    assert not planner.capturable(state((0.6, 0.0, 0.0)))


def test_capture_point_fallback_projects_onto_the_largest_region() -> None:
    config = PlannerConfig(method="capture-point")
    plan = Planner(config).plan(state((6.0, 0.5, 0.0)))
    assert plan.status == "fallback"
    assert plan.region_index == config.levels - 1
    assert plan.landing[0] == pytest.approx(config.leg_length_m - config.region_margin_m)


def test_plan_capture_point_function_uses_the_given_height_and_ground() -> None:
    normals, offsets = halfplanes(SUPPORT)
    family = RegionFamily.from_vertices(default_regions(PlannerConfig()))
    region_normals, region_offsets = family.in_world(FOOT[:2], 0.0, 1)
    plan = plan_capture_point(
        com_position=np.array([0.0, -0.1, 1.2]), com_velocity=np.array([0.5, 0.4, 0.0]),
        zmp_initial=np.array([0.0, -0.1]), ground_z=0.3, z_f=0.9, g=G, period_s=0.6,
        support_normals=normals, support_offsets=offsets, region_normals=region_normals,
        region_offsets=region_offsets,
    )
    omega = math.sqrt(G / 0.9)
    np.testing.assert_allclose(plan.landing, [0.5 / omega, -0.1 + 0.4 / omega, 0.3])
    assert plan.duration_s == 0.6


@pytest.mark.parametrize("velocity", [(0.5, 0.35, 0.0), (1.0, 0.4, 0.05)])
def test_fixed_alpha_cps_uses_its_alpha_and_the_final_zmp_equation(
    velocity: tuple[float, float, float],
) -> None:
    config = PlannerConfig(method="cps-fixed", fixed_alpha=0.8)
    planner = Planner(config)
    inputs = state(velocity)
    details = planner.plan_details(inputs)
    plan = details.plan
    assert plan.status == "feasible"
    assert plan.alpha == 0.8
    expected = final_zmp(plan.zmp_initial, inputs.com_position, inputs.com_velocity, 0.8,
                         plan.omega_i)
    np.testing.assert_allclose(plan.landing[:2], expected, atol=1e-12)
    assert details.candidate_alpha.tolist() == [0.8]
    assert 0.0 < plan.duration_s < math.inf
    # the same state with the α-optimized planner may choose another α, never a larger region
    optimized = Planner(PlannerConfig()).plan(inputs)
    assert optimized.status == "feasible"
    assert optimized.region_index <= plan.region_index


def test_fixed_alpha_cps_falls_back_when_its_alpha_fits_no_region() -> None:
    plan = Planner(PlannerConfig(method="cps-fixed", fixed_alpha=0.55)).plan(
        state((12.0, 0.0, 0.0))
    )
    assert plan.status == "fallback"
