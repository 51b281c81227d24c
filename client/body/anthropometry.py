"""Anthropometric segment parameters scaled from a user's height and mass.

Source: P. de Leva, "Adjustments to Zatsiorsky-Seluyanov's segment inertia
parameters", Journal of Biomechanics 29(9):1223-1230, 1996, Table 4
("Adjusted ... segment inertia parameters"). Transcribed below: for each
segment its endpoints, its longitudinal length in the reference subjects (mm),
its mass as a percentage of body mass, the position of its centre of mass (CoM)
as a percentage of its length measured from the *first* endpoint (de Leva's
"origin"), and its sagittal, transverse and longitudinal radii of gyration as
percentages of its length. Reference subjects: males of stature 1741 mm and
mass 73.0 kg, females of 1735 mm and 61.9 kg.

Rows used by the skeleton (endpoint abbreviations of de Leva):
VERT vertex, CERV cervicale (C7), SUPR suprasternale, MIDG mid-gonion, XYPH xiphion, OMPH omphalion,
MIDH mid-hip joint centre, SJC/EJC/WJC shoulder/elbow/wrist joint centres,
DAC3 tip of the middle finger (3rd dactylion), HJC/KJC/AJC hip/knee/ankle joint
centres, HEEL heel, TTIP tip of the longest toe. Upper trunk, middle trunk and
lower trunk add up to the whole trunk (CERV-MIDH, 603.3 mm in males).

Scaling: lengths scale with height / reference stature, masses with
mass / reference mass (the table's percentages), CoM positions and radii of
gyration with the segment length. A few quantities the table does not give are
project choices, marked as such below (hip and shoulder widths, ankle height,
the foot's heel and ball positions).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SEXES: tuple[str, ...] = ("male", "female")
"""The two reference populations of de Leva's Table 4."""

REFERENCE_STATURE_M: dict[str, float] = {"male": 1.741, "female": 1.735}
"""Mean stature of de Leva's reference subjects, in m."""

REFERENCE_MASS_KG: dict[str, float] = {"male": 73.0, "female": 61.9}
"""Mean body mass of de Leva's reference subjects, in kg."""


@dataclass(frozen=True)
class TableRow:
    """One row of de Leva (1996) Table 4, for one sex.

    Attributes:
        segment: de Leva's segment name.
        endpoints: ``(origin, other end)`` landmark abbreviations.
        length_mm: Longitudinal length in the reference subjects, in mm.
        mass_percent: Segment mass, percent of body mass.
        com_percent: CoM position from the origin landmark, percent of length.
        radius_sagittal_percent: Radius of gyration about the sagittal axis,
            percent of length.
        radius_transverse_percent: About the transverse axis, percent of length.
        radius_longitudinal_percent: About the longitudinal axis, percent of length.
    """

    segment: str
    endpoints: tuple[str, str]
    length_mm: float
    mass_percent: float
    com_percent: float
    radius_sagittal_percent: float
    radius_transverse_percent: float
    radius_longitudinal_percent: float


def _rows(values: dict[str, tuple[tuple[str, str], tuple[float, ...]]]) -> dict[str, TableRow]:
    return {name: TableRow(name, ends, *numbers) for name, (ends, numbers) in values.items()}


# de Leva (1996) Table 4: length (mm), mass %, CoM %, r_sag %, r_trans %, r_long %.
DE_LEVA_1996: dict[str, dict[str, TableRow]] = {
    "male": _rows(
        {
            "head": (("VERT", "MIDG"), (203.3, 6.94, 59.76, 36.2, 37.6, 31.2)),
            "head_cervicale": (("VERT", "CERV"), (242.9, 6.94, 50.02, 30.3, 31.5, 26.1)),
            "trunk": (("SUPR", "MIDH"), (531.9, 43.46, 44.86, 37.2, 34.7, 19.1)),
            "trunk_cervicale": (("CERV", "MIDH"), (603.3, 43.46, 51.38, 32.8, 30.6, 16.9)),
            "upper_trunk_cervicale": (("CERV", "XYPH"), (242.1, 15.96, 50.66, 50.5, 32.0, 46.5)),
            "middle_trunk": (("XYPH", "OMPH"), (215.5, 16.33, 45.02, 48.2, 38.3, 46.8)),
            "lower_trunk": (("OMPH", "MIDH"), (145.7, 11.17, 61.15, 61.5, 55.1, 58.7)),
            "upper_arm": (("SJC", "EJC"), (281.7, 2.71, 57.72, 28.5, 26.9, 15.8)),
            "forearm": (("EJC", "WJC"), (268.9, 1.62, 45.74, 27.6, 26.5, 12.1)),
            "hand_dactylion": (("WJC", "DAC3"), (187.9, 0.61, 36.24, 28.8, 23.5, 18.4)),
            "thigh": (("HJC", "KJC"), (422.2, 14.16, 40.95, 32.9, 32.9, 14.9)),
            "shank_ankle": (("KJC", "AJC"), (440.3, 4.33, 43.95, 25.1, 24.6, 10.2)),
            "foot": (("HEEL", "TTIP"), (258.1, 1.37, 44.15, 25.7, 24.5, 12.4)),
        }
    ),
    "female": _rows(
        {
            "head": (("VERT", "MIDG"), (200.2, 6.68, 58.94, 33.0, 35.9, 31.8)),
            "head_cervicale": (("VERT", "CERV"), (243.7, 6.68, 48.41, 27.1, 29.5, 26.1)),
            "trunk": (("SUPR", "MIDH"), (529.3, 42.57, 41.51, 35.7, 33.9, 17.1)),
            "trunk_cervicale": (("CERV", "MIDH"), (614.8, 42.57, 49.64, 30.7, 29.2, 14.7)),
            "upper_trunk_cervicale": (("CERV", "XYPH"), (228.0, 15.45, 50.50, 46.6, 31.4, 44.9)),
            "middle_trunk": (("XYPH", "OMPH"), (205.3, 14.65, 45.12, 43.3, 35.4, 41.5)),
            "lower_trunk": (("OMPH", "MIDH"), (181.5, 12.47, 49.20, 43.3, 40.2, 44.4)),
            "upper_arm": (("SJC", "EJC"), (275.1, 2.55, 57.54, 27.8, 26.0, 14.8)),
            "forearm": (("EJC", "WJC"), (264.3, 1.38, 45.59, 26.1, 25.7, 9.4)),
            "hand_dactylion": (("WJC", "DAC3"), (170.1, 0.56, 34.27, 24.4, 20.8, 15.4)),
            "thigh": (("HJC", "KJC"), (368.5, 14.78, 36.12, 36.9, 36.4, 16.2)),
            "shank_ankle": (("KJC", "AJC"), (438.6, 4.81, 43.52, 26.7, 26.3, 9.2)),
            "foot": (("HEEL", "TTIP"), (228.3, 1.29, 40.14, 29.9, 27.9, 13.9)),
        }
    ),
}
"""de Leva (1996) Table 4, the rows the skeleton uses, by sex and segment."""

# Project choices for dimensions the table does not give (fractions of height):
HIP_WIDTH_PER_HEIGHT = 0.10
"""Distance between the two hip joint centres / height (project choice)."""
SHOULDER_WIDTH_PER_HEIGHT = 0.20
"""Distance between the two shoulder joint centres / height (project choice)."""
ANKLE_HEIGHT_PER_HEIGHT = 0.039
"""Ankle joint centre above the sole / height (Drillis & Contini's proportion, as in
D. A. Winter, Biomechanics and Motor Control of Human Movement, Fig. 4.1)."""
HEEL_BEHIND_ANKLE_PER_FOOT = 0.22
"""Heel behind the ankle joint centre / foot length (project choice)."""
BALL_FROM_HEEL_PER_FOOT = 0.72
"""Ball of the foot (metatarsophalangeal joints) from the heel / foot length (project choice)."""
DRAWING_DENSITY_KG_M3 = 1000.0
"""Density of the uniform cylinder that gives a segment's drawing radius (project choice)."""


@dataclass(frozen=True)
class SegmentParameters:
    """Scaled inertial parameters of one body segment.

    Attributes:
        name: de Leva's segment name (a key of ``DE_LEVA_1996[sex]``).
        length_m: Length between the row's two endpoints, in m.
        mass_kg: Mass, in kg.
        com_from_origin_m: CoM distance from the row's origin landmark, in m.
        radii_of_gyration_m: ``(3,)`` sagittal, transverse and longitudinal radii
            of gyration about the CoM, in m.
    """

    name: str
    length_m: float
    mass_kg: float
    com_from_origin_m: float
    radii_of_gyration_m: np.ndarray

    @property
    def principal_inertia_kg_m2(self) -> np.ndarray:
        """``(3,)`` principal moments of inertia about the CoM (m r^2), in kg m^2."""
        return self.mass_kg * self.radii_of_gyration_m**2


def _check_body(height_m: float, mass_kg: float, sex: str) -> None:
    if not np.isfinite(height_m) or not 0.5 <= height_m <= 2.5:
        raise ValueError(f"height_m: expected a finite height in [0.5, 2.5] m, got {height_m!r}")
    if not np.isfinite(mass_kg) or not 10.0 <= mass_kg <= 300.0:
        raise ValueError(f"mass_kg: expected a finite mass in [10, 300] kg, got {mass_kg!r}")
    if sex not in SEXES:
        raise ValueError(f"sex: expected one of {SEXES}, got {sex!r}")


def segment_parameters(
    height_m: float, mass_kg: float, sex: str = "male"
) -> dict[str, SegmentParameters]:
    """All table rows scaled to one body.

    Args:
        height_m: Standing height, in m.
        mass_kg: Body mass, in kg.
        sex: ``"male"`` or ``"female"``: which reference population to scale.

    Returns:
        Scaled parameters by de Leva segment name.

    Raises:
        ValueError: If a parameter is out of range.
    """
    _check_body(height_m, mass_kg, sex)
    length_scale = height_m / REFERENCE_STATURE_M[sex]
    out: dict[str, SegmentParameters] = {}
    for name, row in DE_LEVA_1996[sex].items():
        length = row.length_mm * 1e-3 * length_scale
        radii = (
            np.array(
                [
                    row.radius_sagittal_percent,
                    row.radius_transverse_percent,
                    row.radius_longitudinal_percent,
                ]
            )
            * 0.01
            * length
        )
        out[name] = SegmentParameters(
            name=name,
            length_m=length,
            mass_kg=row.mass_percent * 0.01 * mass_kg,
            com_from_origin_m=row.com_percent * 0.01 * length,
            radii_of_gyration_m=radii,
        )
    return out


def drawing_radius(mass_kg: float, length_m: float) -> float:
    """Radius of a uniform cylinder of ``DRAWING_DENSITY_KG_M3`` with this mass and length, m."""
    if mass_kg <= 0.0 or length_m <= 0.0:
        return 0.0
    return float(np.sqrt(mass_kg / (DRAWING_DENSITY_KG_M3 * np.pi * length_m)))
