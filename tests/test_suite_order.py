"""tests/suite_order.py: the long tests lead the worker shares, nothing lost or repeated."""

from tests.suite_order import share_sizes, spread

# A collection of 30: five long tests among short ones, their wall times [s].
LONG = {3: 50.0, 7: 35.0, 8: 35.0, 20: 28.0, 29: 14.0}
ITEMS = list(range(30))


def wall_s(item: int) -> float | None:
    return LONG.get(item)


def shares(order: list[int], n_workers: int) -> list[list[int]]:
    out, start = [], 0
    for size in share_sizes(len(order), n_workers):
        out.append(order[start:start + size])
        start += size
    return out


def test_the_shares_are_worksteals_first_split() -> None:
    # xdist's worksteal hands the i-th idle worker left // (n - i) of what is left
    assert share_sizes(10, 3) == [3, 3, 4]
    assert share_sizes(30, 3) == [10, 10, 10]
    assert share_sizes(2, 3) == [0, 1, 1]
    assert sum(share_sizes(1207, 4)) == 1207


def test_each_share_starts_with_its_long_tests_longest_first() -> None:
    order = spread(ITEMS, wall_s, 3)
    assert sorted(order) == ITEMS  # a permutation
    parts = shares(order, 3)
    # longest first to the least loaded share: 50 | 35 | 35, then 28 to the second (the
    # first of the two at 35 s) and 14 to the third, the least loaded then
    assert [p[:2] for p in parts] == [[3, 0], [7, 20], [8, 29]]
    loads = [sum(LONG.get(i, 0.0) for i in p) for p in parts]
    assert max(loads) - min(loads) <= max(LONG.values())
    for part in parts:  # the short tests keep the collection's order
        short = [i for i in part if i not in LONG]
        assert short == sorted(short)


def test_nothing_to_spread_keeps_the_collection_order() -> None:
    assert spread(ITEMS, wall_s, 1) == ITEMS  # one worker
    assert spread(ITEMS, lambda _: None, 3) == ITEMS  # no long test
    assert spread([1, 2, 3], lambda _: 10.0, 3) == [1, 2, 3]  # a share too small for its own
