"""A GL buffer rewritten every frame, shared by the renderer's passes."""

from __future__ import annotations

import moderngl
import numpy as np


class StreamBuffer:
    """A GL buffer rewritten every frame (orphaned, then written in place).

    Args:
        ctx: The context.
        initial_bytes: Capacity to reserve at first, bytes (it grows as needed).
    """

    def __init__(self, ctx: moderngl.Context, initial_bytes: int):
        self.capacity = max(64, initial_bytes)
        self.buffer = ctx.buffer(reserve=self.capacity, dynamic=True)

    def upload(self, data: np.ndarray) -> bool:
        """Write ``data`` as float32; True when the buffer had to grow (its VAO stays valid)."""
        grown = data.nbytes > self.capacity
        if grown:
            self.capacity = max(data.nbytes, 2 * self.capacity)
        self.buffer.orphan(self.capacity)
        if data.nbytes:
            self.buffer.write(np.ascontiguousarray(data, dtype=np.float32))
        return grown
