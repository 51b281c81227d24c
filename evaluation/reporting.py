"""Output helpers shared by ``footfall reconstruct`` and ``footfall eval``: JSON and progress."""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping


def json_ready(metrics: Mapping[str, float | None]) -> dict[str, float | None]:
    """Metrics with NaN replaced by ``None`` (strict JSON has no NaN)."""
    return {
        key: (None if isinstance(value, float) and not math.isfinite(value) else value)
        for key, value in metrics.items()
    }


class ProgressBar:
    """A one-line text progress bar on stderr."""

    def __init__(self, label: str, enabled: bool = True, width: int = 30) -> None:
        self.label = label
        self.enabled = enabled
        self.width = width

    def __call__(self, done: int, total: int) -> None:
        """Redraw the bar at ``done`` out of ``total``."""
        if not self.enabled or total <= 0:
            return
        filled = int(self.width * done / total)
        bar = "#" * filled + "-" * (self.width - filled)
        end = "\n" if done >= total else ""
        print(f"\r{self.label} [{bar}] {done}/{total}", end=end, file=sys.stderr, flush=True)
