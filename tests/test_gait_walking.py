"""The gait's landing rules on a whole walk, end to end through the avatar.

On the project's own inverted-pendulum double loop (its measured ZMP is the
walker's footprints, which score 1.0), landing when the measured ZMP starts
its transfer keeps the avatar in step with the walker; landing at the plan's
t_c (which the projected r_i makes ~0) drifts half a cycle out of phase.
Measured with seed 0 over 15 s: transfer rule 0.72, plan rule 0.54.
"""

from __future__ import annotations

from dataclasses import replace

import pytest

import client.avatar
from client.avatar import AvatarConfig
from client.gait import GaitConfig
from client.reconstruct import reconstruct
from client.sources import load_recording

SPEC = "synthetic:figure8?duration=15"


def _run(monkeypatch: pytest.MonkeyPatch, rule: str) -> dict[str, float]:
    original = GaitConfig.for_body

    def for_body(height_m: float, **overrides: float | str) -> GaitConfig:
        return replace(original(height_m, **overrides), landing_rule=rule)

    monkeypatch.setattr(client.avatar.GaitConfig, "for_body", staticmethod(for_body))
    frames = load_recording(SPEC, seed=0).frames()
    return reconstruct(frames, AvatarConfig(method="cps")).metrics


def test_transfer_rule_keeps_the_avatar_in_step_with_the_walker(monkeypatch):
    transfer = _run(monkeypatch, "transfer")
    plan = _run(monkeypatch, "plan")
    assert transfer["contact_stability"] >= plan["contact_stability"] + 0.15
    assert 0.9 <= transfer["step_count_ratio"] <= 1.1
    assert transfer["foot_skating_m"] == 0.0
