"""Build the compiled kernel of the capture-problem solver (the rest is in pyproject.toml)."""

from setuptools import Extension, setup

setup(
    ext_modules=[
        Extension(
            "solver.backends._active_set",
            sources=["solver/backends/_active_set.c"],
            extra_compile_args=["-O3", "-std=c99"],
        )
    ]
)
