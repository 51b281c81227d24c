"""The gait's landing rules on a whole walk, end to end through the avatar.

On the project's own inverted-pendulum double loop (its measured ZMP is the
walker's footprints, which score 1.0), landing when the measured ZMP starts
its transfer keeps the avatar in step with the walker; landing at the plan's
t_c (which the projected r_i makes ~0) drifts half a cycle out of phase.
Measured with seed 0 over 15 s: transfer rule 0.72, plan rule 0.54.
"""

from __future__ import annotations

import pytest

from client.avatar import AvatarConfig
from client.reconstruct import reconstruct
from client.sources import load_recording

SPEC = "synthetic:figure8?duration=15"


def _run(rule: str) -> dict[str, float]:
    frames = load_recording(SPEC, seed=0).frames()
    return reconstruct(frames, AvatarConfig(method="cps", landing_rule=rule)).metrics


def test_transfer_rule_keeps_the_avatar_in_step_with_the_walker():
    transfer = _run("transfer")
    plan = _run("plan")
    assert transfer["contact_stability"] >= plan["contact_stability"] + 0.15
    assert 0.9 <= transfer["step_count_ratio"] <= 1.1
    assert transfer["foot_skating_m"] == 0.0


def test_avatar_rejects_an_unknown_landing_rule():
    with pytest.raises(ValueError, match="landing_rule"):
        AvatarConfig(landing_rule="whenever")
