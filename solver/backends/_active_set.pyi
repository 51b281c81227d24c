from typing import Any

def solve(
    size: int,
    n: int,
    delta: Any,
    table: Any,
    phi_out: Any,
    iterations_out: Any,
    converged_out: Any,
) -> None: ...
def derive(
    size: int,
    n: int,
    delta: Any,
    table: Any,
    phi: Any,
    residual_out: Any,
    violation_out: Any,
    lambda_out: Any,
    cost_out: Any,
    omega_out: Any,
) -> None: ...
