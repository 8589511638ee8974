"""bem._runtime.parallel.run_blocks: ranges covering the work, inline below the cost threshold."""

from __future__ import annotations

import threading

import pytest

from bem._runtime import parallel


def _recorder():
    calls: list[tuple[int, int, str]] = []
    lock = threading.Lock()

    def kernel(lo: int, hi: int, out: list) -> None:
        with lock:
            calls.append((lo, hi, threading.current_thread().name))
        out[lo:hi] = [1] * (hi - lo)

    return calls, kernel


@pytest.fixture
def two_threads():
    old = parallel.set_threads(2)
    yield
    parallel.set_threads(old)


def test_small_cost_runs_inline_in_one_call(two_threads):
    calls, kernel = _recorder()
    out = [0] * 50
    parallel.run_blocks(kernel, 50, out, cost=parallel.PARALLEL_MIN_COST - 1)
    assert calls == [(0, 50, threading.current_thread().name)]
    assert out == [1] * 50


def test_large_cost_is_split_into_ranges_covering_the_work(two_threads):
    calls, kernel = _recorder()
    out = [0] * 50
    parallel.run_blocks(kernel, 50, out, cost=parallel.PARALLEL_MIN_COST)
    assert len(calls) == min(50, 2 * parallel.BLOCKS_PER_THREAD)
    assert sorted((lo, hi) for lo, hi, _ in calls)[0][0] == 0
    ranges = sorted((lo, hi) for lo, hi, _ in calls)
    assert all(a[1] == b[0] for a, b in zip(ranges, ranges[1:], strict=False)) and ranges[-1][1] == 50
    assert all(name.startswith("bem-kernel") for _, _, name in calls)
    assert out == [1] * 50


def test_block_errors_are_raised(two_threads):
    def kernel(lo: int, hi: int) -> None:
        if lo > 0:
            raise RuntimeError(f"block {lo}")

    with pytest.raises(RuntimeError, match="block"):
        parallel.run_blocks(kernel, 40, cost=10 * parallel.PARALLEL_MIN_COST)
