"""Every optional C kernel is built wherever a compiler and the Python headers exist.

The kernels are optional extensions (setup.py): without a compiler the numpy
twins run. With one, a failed build is a bug, and it would make the tests that
compare each kernel with its twin skip.
"""

from __future__ import annotations

import importlib
import shutil
import sysconfig
from pathlib import Path

import pytest

CAN_BUILD = (shutil.which("cc") or shutil.which("gcc")) is not None and (
    Path(sysconfig.get_paths()["include"]) / "Python.h"
).exists()


@pytest.mark.skipif(not CAN_BUILD, reason="no C compiler or Python headers: numpy twins only")
@pytest.mark.parametrize(
    ("module", "flag"),
    [
        ("footfall.solver.backends.fast", "COMPILED"),
        ("footfall.solver.planner", "ALPHA_TABLE_COMPILED"),
        ("footfall.solver.planner", "VERTICAL_RANGE_COMPILED"),
        ("footfall.client.body.kinematics", "KINEMATICS_COMPILED"),
        ("footfall.client.body.analytic", "ANALYTIC_COMPILED"),
        ("footfall.server.ingest", "SCREEN_COMPILED"),
    ],
)
def test_the_compiled_kernel_is_built(module: str, flag: str) -> None:
    assert getattr(importlib.import_module(module), flag) is True
