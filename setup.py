"""Build the compiled kernel of the capture-problem solver (the rest is in pyproject.toml).

The extension is optional: without a C compiler or the Python headers the
install still succeeds and the ``fast`` backend falls back to its numpy twin
(same answers, about 100x slower). ``solver.backends.fast.COMPILED`` tells.
"""

from setuptools import Extension, setup

setup(
    ext_modules=[
        Extension(
            "solver.backends._active_set",
            sources=["solver/backends/_active_set.c"],
            extra_compile_args=["-O3", "-std=c99", "-fno-math-errno"],
            optional=True,
        )
    ]
)
