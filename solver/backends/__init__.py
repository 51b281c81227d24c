"""Capture-problem backends, one module each, behind one interface.

A backend module defines::

    def prepare(n: int) -> object: ...          # built once per n (and cached)
    def solve_raw(prepared, delta (B, n), table (B, 8)) -> (phi (B, n+1),
                  iterations (B,), converged (B,))

``table`` columns are ``footfall.solver.capture_problem.SCALAR_PARAMETERS``. Backends
only compute; ``footfall.solver.capture_problem`` validates the input and checks every
answer against the constraints before calling it optimal.

Names:
    ``fast``: the compiled active-set SQP (``_active_set`` C extension), or its
        numpy twin when the extension is not built.
    ``numpy``: the active-set SQP in pure numpy (``active_set.py``).
    ``casadi``: CasADi + IPOPT on the exact problem, the reference.
"""

from __future__ import annotations

import importlib
from types import ModuleType

BACKENDS: dict[str, str] = {
    "fast": "footfall.solver.backends.fast",
    "numpy": "footfall.solver.backends.active_set",
    "casadi": "footfall.solver.backends.casadi_ipopt",
}


def get_backend(name: str) -> ModuleType:
    """The backend module called ``name``.

    Raises:
        ValueError: naming ``backend`` when it is unknown.
    """
    if name not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {name!r}")
    return importlib.import_module(BACKENDS[name])
