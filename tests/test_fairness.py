"""``footfall.server.fairness``: one connection's flood costs only itself."""

import pytest

from footfall.server.fairness import ConnectionBudget


def test_a_connection_gets_its_burst_then_its_rate():
    budget = ConnectionBudget(rate_hz=100.0, burst=10.0)
    assert all(budget.allow(b"a", 0.0) for _ in range(10))
    assert not budget.allow(b"a", 0.0)  # the burst is spent
    assert budget.allow(b"b", 0.0)  # another connection has its own
    # 0.05 s later, five more messages were earned, not more
    granted = sum(budget.allow(b"a", 0.05) for _ in range(20))
    assert granted == 5
    assert budget.dropped == 1 + 15


def test_a_client_at_1000_hz_is_never_dropped_by_the_server_default():
    budget = ConnectionBudget(rate_hz=1500.0, burst=150.0)
    allowed = []
    for k in range(5000):  # 5 s of states at 1000 Hz, a heartbeat and a skeleton each 0.1 s
        allowed.append(budget.allow(b"client", k / 1000.0))
        if k % 100 == 0:
            allowed += [budget.allow(b"client", k / 1000.0) for _ in range(2)]
    assert all(allowed) and budget.dropped == 0


def test_idle_connections_are_forgotten_and_memory_is_bounded():
    budget = ConnectionBudget(rate_hz=10.0, burst=2.0, max_connections=100)
    for k in range(1000):
        budget.allow(k.to_bytes(4, "big"), float(k))
    assert len(budget) <= 100
    budget.prune(1000.0, idle_s=10.0)
    assert len(budget) <= 11


@pytest.mark.parametrize(("rate", "burst"), [(0.0, 10.0), (10.0, 0.5), (float("nan"), 2.0)])
def test_bad_budgets_are_refused(rate, burst):
    with pytest.raises(ValueError):
        ConnectionBudget(rate, burst)
