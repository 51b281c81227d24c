"""Build the compiled kernels (the rest is in pyproject.toml).

``footfall.solver.backends._active_set``: the capture-problem solver of the ``fast``
backend; ``footfall.solver._alpha_table``: the planner's feasible-alpha table;
``footfall.solver._vertical_range``: the planner's feasible vertical omega range
(built with ``-ffp-contract=off``: no FMA, so it gives the numpy twin's answers
to the last bit); ``footfall.client.body._kinematics``: the body's forward kinematics and segment
quaternions; ``footfall.client.body._analytic``: the closed-form leg and arm IK (the
Python twins' answers to the last bit); ``footfall.server._ingest``: the server's
check of an incoming avatar state, straight from its wire bytes. All are optional: without a C
compiler or the Python headers the install still succeeds and the numpy (or
Python) twins give the same answers, slower
(``footfall.solver.backends.fast.COMPILED``, ``footfall.solver.planner.ALPHA_TABLE_COMPILED``,
``footfall.solver.planner.VERTICAL_RANGE_COMPILED``,
``footfall.client.body.kinematics.KINEMATICS_COMPILED`` and
``footfall.client.body.analytic.ANALYTIC_COMPILED`` and
``footfall.server.ingest.SCREEN_COMPILED`` tell).
"""

from setuptools import Extension, setup

COMPILE_ARGS = ["-O3", "-std=c99", "-fno-math-errno"]


def kernel(name: str, *extra_args: str) -> Extension:
    """An optional extension ``name`` built from the C file of the same dotted path."""
    source = name.removeprefix("footfall.").replace(".", "/") + ".c"  # package-dir mapping
    return Extension(
        name, sources=[source], extra_compile_args=[*COMPILE_ARGS, *extra_args], optional=True
    )


setup(
    ext_modules=[
        kernel("footfall.solver.backends._active_set"),
        kernel("footfall.solver._alpha_table"),
        kernel("footfall.solver._vertical_range", "-ffp-contract=off"),  # no FMA: as numpy
        kernel("footfall.client.body._kinematics"),
        kernel("footfall.server._ingest", "-ffp-contract=off"),
        # no FMA, and pow(x, 2) from libm as Python's x**2 (not x*x): bit-equal to Python
        kernel("footfall.client.body._analytic", "-ffp-contract=off", "-fno-builtin-pow"),
    ]
)
