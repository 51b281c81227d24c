import numpy as np
import pytest

from footfall.client.body import anthropometry
from footfall.client.body.anthropometry import DE_LEVA_1996, segment_parameters

# The segments one body is made of in the skeleton (trunk as its three parts).
BODY_ROWS = {
    "head_cervicale": 1,
    "upper_trunk_cervicale": 1,
    "middle_trunk": 1,
    "lower_trunk": 1,
    "upper_arm": 2,
    "forearm": 2,
    "hand_dactylion": 2,
    "thigh": 2,
    "shank_ankle": 2,
    "foot": 2,
}


@pytest.mark.parametrize("sex", ["male", "female"])
def test_segment_masses_of_the_table_add_up_to_the_whole_body(sex):
    total = sum(DE_LEVA_1996[sex][row].mass_percent * count for row, count in BODY_ROWS.items())
    assert total == pytest.approx(100.0, abs=0.02)


@pytest.mark.parametrize("sex", ["male", "female"])
def test_trunk_parts_add_up_to_the_cervicale_to_mid_hip_trunk(sex):
    rows = DE_LEVA_1996[sex]
    parts = ("upper_trunk_cervicale", "middle_trunk", "lower_trunk")
    assert sum(rows[p].length_mm for p in parts) == pytest.approx(
        rows["trunk_cervicale"].length_mm, abs=0.15
    )
    assert sum(rows[p].mass_percent for p in parts) == pytest.approx(
        rows["trunk_cervicale"].mass_percent, abs=0.01
    )


def test_transcribed_numbers_match_de_leva_table_4():
    male, female = DE_LEVA_1996["male"], DE_LEVA_1996["female"]
    assert (male["thigh"].length_mm, male["thigh"].mass_percent, male["thigh"].com_percent) == (
        422.2,
        14.16,
        40.95,
    )
    assert (female["thigh"].length_mm, female["thigh"].mass_percent) == (368.5, 14.78)
    assert male["head_cervicale"].endpoints == ("VERT", "CERV")
    assert male["upper_arm"].radius_longitudinal_percent == 15.8
    assert female["foot"].com_percent == 40.14


@pytest.mark.parametrize(
    ("sex", "height_m", "mass_kg"),
    [("male", 1.90, 95.0), ("female", 1.58, 52.0), ("male", 1.741, 73.0)],
)
def test_scaling_follows_the_table_for_two_body_sizes(sex, height_m, mass_kg):
    scaled = segment_parameters(height_m, mass_kg, sex)
    stature = anthropometry.REFERENCE_STATURE_M[sex]
    for name, row in DE_LEVA_1996[sex].items():
        parameters = scaled[name]
        length = row.length_mm / 1000.0 * height_m / stature
        assert parameters.length_m == pytest.approx(length, rel=1e-12)
        assert parameters.mass_kg == pytest.approx(row.mass_percent / 100.0 * mass_kg, rel=1e-12)
        assert parameters.com_from_origin_m == pytest.approx(row.com_percent / 100.0 * length)
        radii = np.array(
            [
                row.radius_sagittal_percent,
                row.radius_transverse_percent,
                row.radius_longitudinal_percent,
            ]
        )
        np.testing.assert_allclose(parameters.radii_of_gyration_m, radii / 100.0 * length)
        np.testing.assert_allclose(
            parameters.principal_inertia_kg_m2, parameters.mass_kg * (radii / 100.0 * length) ** 2
        )


def test_reference_subject_gets_the_table_lengths_in_metres():
    scaled = segment_parameters(1.741, 73.0, "male")
    assert scaled["thigh"].length_m == pytest.approx(0.4222)
    assert scaled["thigh"].mass_kg == pytest.approx(0.1416 * 73.0)
    assert scaled["shank_ankle"].com_from_origin_m == pytest.approx(0.4395 * 0.4403)


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        ((0.2, 70.0, "male"), "height_m: expected a finite height in [0.5, 2.5] m, got 0.2"),
        ((1.7, float("nan"), "male"), "mass_kg: expected a finite mass in [10, 300] kg, got nan"),
        ((1.7, 70.0, "x"), "sex: expected one of ('male', 'female'), got 'x'"),
    ],
)
def test_bad_body_is_rejected_with_the_parameter_named(arguments, message):
    with pytest.raises(ValueError) as error:
        segment_parameters(*arguments)
    assert str(error.value) == message


def test_drawing_radius_is_that_of_a_uniform_cylinder():
    radius = anthropometry.drawing_radius(10.0, 0.4)
    assert np.pi * radius**2 * 0.4 * anthropometry.DRAWING_DENSITY_KG_M3 == pytest.approx(10.0)
    assert anthropometry.drawing_radius(0.0, 0.4) == 0.0
