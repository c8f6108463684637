"""The order of the suite's tests for pytest-xdist's work stealing: long ones first, spread.

``--dist worksteal`` (what ``scripts/flexlink test`` runs) hands each of its n workers one
contiguous share of the collection at the start, the i-th of the ``r // (n - i)`` tests still
unassigned (``r``), and a worker that runs out later steals half of the longest remaining queue
from its end. In collection order the longest tests, a closed-loop pipeline run of 50 s among
them, came late in their workers' shares, and the run ended with one worker on one of them
while the others had nothing left to take.

:func:`spread` reorders the collection so that each share starts with its part of the long
tests (those marked ``long_running``), dealt longest first to the share with the least long
work so far (longest processing time first), and the other tests follow in collection order,
so that a module's tests stay together and a worker out of work steals short ones. The order
changes no test's outcome: every worker collects the same items and sorts them the same way.
conftest.py applies it in every xdist worker (a worker cannot tell the controller's ``--dist``;
under the other modes it is only another order).
"""

from collections.abc import Callable, Sequence
from typing import TypeVar

T = TypeVar('T')

MARKER = 'long_running'


def share_sizes(n_items: int, n_workers: int) -> list[int]:
    """Return the sizes of the shares worksteal's first distribution hands out, in order."""
    sizes, left = [], n_items
    for i in range(n_workers):
        size = left // (n_workers - i)
        sizes.append(size)
        left -= size
    return sizes


def spread(items: Sequence[T], wall_s: Callable[[T], float | None], n_workers: int) -> list[T]:
    """Return ``items`` ordered so that each worker's first share starts with its long tests.

    ``wall_s(item)`` is an item's expected wall time [s], None for a short one. With fewer than
    two workers, no long item, or a share too small for the long items dealt to it, the order
    is the collection's.
    """
    weights = [wall_s(item) for item in items]
    longs = sorted(((w, i) for i, w in enumerate(weights) if w is not None),
                   key=lambda long: (-long[0], long[1]))
    if n_workers < 2 or not longs:
        return list(items)
    sizes = share_sizes(len(items), n_workers)
    dealt: list[list[int]] = [[] for _ in range(n_workers)]
    loads = [0.0] * n_workers
    for w, i in longs:
        share = min(range(n_workers), key=lambda s: (loads[s], s))
        dealt[share].append(i)
        loads[share] += w
    if any(len(d) > size for d, size in zip(dealt, sizes, strict=True)):
        return list(items)
    shorts = iter(i for i, w in enumerate(weights) if w is None)
    order: list[int] = []
    for d, size in zip(dealt, sizes, strict=True):
        order.extend(d)
        order.extend(next(shorts) for _ in range(size - len(d)))
    return [items[i] for i in order]
