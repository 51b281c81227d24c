"""Fair ingest: a token bucket per connection, so that one flooding peer costs only itself.

ZeroMQ's ROUTER already takes messages from its peers in turn, but every
message it hands over costs the server a parse and a check. A peer that sends
faster than any client can (a client ticks at most at 1000 Hz) fills each
wake-up's batch with its own messages, and every operator's state waits
behind them. ``ConnectionBudget`` grants each connection ``rate_hz`` messages
per second with bursts of ``burst``; the server drops what a connection sends
beyond that before parsing it, and counts it (``flood``).

Pure Python, no sockets: the server calls ``allow`` once per message.
"""

from __future__ import annotations

import math


class ConnectionBudget:
    """Token buckets of the connections, by ZeroMQ routing id.

    Args:
        rate_hz: Messages per second a connection may send on average.
        burst: Messages a connection may send at once after a pause.
        max_connections: Most connections remembered; past it the longest
            idle ones are forgotten first (``prune``), so that a flood of new
            connections cannot grow memory.

    Raises:
        ValueError: a rate or burst that is not a finite positive number.
    """

    def __init__(self, rate_hz: float, burst: float, max_connections: int = 100_000) -> None:
        for name, value in (("rate_hz", rate_hz), ("burst", burst)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name}: expected a finite value > 0, got {value!r}")
        if burst < 1:
            raise ValueError(f"burst: expected at least 1 message, got {burst!r}")
        self.rate_hz = float(rate_hz)
        self.burst = float(burst)
        self.max_connections = max_connections
        self._buckets: dict[bytes, list[float]] = {}  # id -> [tokens, time of last refill]
        self.dropped = 0

    def __len__(self) -> int:
        return len(self._buckets)

    def allow(self, identity: bytes, now_s: float) -> bool:
        """Whether the connection ``identity`` may have one more message handled at ``now_s``."""
        bucket = self._buckets.get(identity)
        if bucket is None:
            if len(self._buckets) >= self.max_connections:
                self.prune(now_s, 0.0, keep=self.max_connections // 2)
            self._buckets[identity] = [self.burst - 1.0, now_s]
            return True
        tokens = min(self.burst, bucket[0] + (now_s - bucket[1]) * self.rate_hz)
        bucket[1] = now_s
        if tokens < 1.0:
            bucket[0] = tokens
            self.dropped += 1
            return False
        bucket[0] = tokens - 1.0
        return True

    def prune(self, now_s: float, idle_s: float, keep: int | None = None) -> None:
        """Forget connections idle for more than ``idle_s`` (and beyond ``keep``, the idlest)."""
        buckets = self._buckets
        stale = [identity for identity, (_, last) in buckets.items() if now_s - last > idle_s]
        if keep is not None and len(buckets) - len(stale) > keep:
            by_age = sorted(buckets, key=lambda identity: buckets[identity][1])
            stale = by_age[: len(buckets) - keep]
        for identity in stale:
            del buckets[identity]
