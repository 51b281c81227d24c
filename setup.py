"""Build the compiled kernels (the rest is in pyproject.toml).

``solver.backends._active_set``: the capture-problem solver of the ``fast``
backend; ``solver._alpha_table``: the planner's feasible-alpha table;
``solver._vertical_range``: the planner's feasible vertical omega range
(built with ``-ffp-contract=off``: no FMA, so it gives the numpy twin's answers
to the last bit); ``client.body._kinematics``: the body's forward kinematics and segment
quaternions. All are optional: without a C compiler or the Python headers the
install still succeeds and the numpy twins give the same answers, slower
(``solver.backends.fast.COMPILED``, ``solver.planner.ALPHA_TABLE_COMPILED``,
``solver.planner.VERTICAL_RANGE_COMPILED`` and
``client.body.kinematics.KINEMATICS_COMPILED`` tell).
"""

from setuptools import Extension, setup

setup(
    ext_modules=[
        Extension(
            "solver.backends._active_set",
            sources=["solver/backends/_active_set.c"],
            extra_compile_args=["-O3", "-std=c99", "-fno-math-errno"],
            optional=True,
        ),
        Extension(
            "solver._alpha_table",
            sources=["solver/_alpha_table.c"],
            extra_compile_args=["-O3", "-std=c99", "-fno-math-errno"],
            optional=True,
        ),
        Extension(
            "solver._vertical_range",
            sources=["solver/_vertical_range.c"],
            extra_compile_args=["-O3", "-std=c99", "-fno-math-errno", "-ffp-contract=off"],
            optional=True,
        ),
        Extension(
            "client.body._kinematics",
            sources=["client/body/_kinematics.c"],
            extra_compile_args=["-O3", "-std=c99", "-fno-math-errno"],
            optional=True,
        ),
    ]
)
