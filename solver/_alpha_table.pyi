from typing import Any

def alpha_table(
    regions: int,
    m: int,
    u: Any,
    v: Any,
    w: Any,
    lower_out: Any,
    upper_out: Any,
) -> None: ...
