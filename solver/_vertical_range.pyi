from typing import Any

def vertical_range(
    samples: int,
    columns: int,
    delta: Any,
    rest: Any,
    g: float,
    z_bar: float,
    zd_bar: float,
    z_f: float,
) -> tuple[float, float]: ...
