"""SimClock: when the simulator steps, how many steps, lockstep and the published clock."""

import itertools

from flexlink_sim.sim_clock import MAX_BATCH_STEPS, MAX_TICK_WALL_NS, SimClock

MS = 1_000_000  # [ns]
DT_NS = 2 * MS  # 500 Hz steps
PERIOD_NS = 10 * MS  # 100 Hz clock
DELAY_NS = 10 * MS
START_NS = 1_000 * MS  # the simulator's first clock value


def _source(**kwargs: object) -> SimClock:
    args: dict = dict(dt_ns=DT_NS, clock_period_ns=PERIOD_NS, delay_ns=DELAY_NS,
                      clock_ns=START_NS, wall_ns=0, time_source=True)
    return SimClock(**{**args, **kwargs})


def _run_tick(clock: SimClock, wall_ns: int, newest_ns: int | None = None,
              now_ns: int | None = None) -> tuple[int, list[int]]:
    """One tick as the node runs it: (steps taken, clock values published)."""
    clock.begin_tick(wall_ns, now_ns)
    taken, published = 0, []
    while steps := clock.next_steps(newest_ns, wall_ns):
        for _ in range(steps):
            clock_ns = clock.advance(1, wall_ns)
            if clock_ns is not None:
                published.append(clock_ns)
        taken += steps
    held_ns = clock.held_clock(wall_ns)
    if held_ns is not None:
        published.append(held_ns)
    return taken, published


def test_physics_starts_the_delay_behind_the_clock() -> None:
    clock = _source()
    assert clock.physics_ns == START_NS - DELAY_NS


def test_time_source_steps_real_time_factor_times_the_wall_time() -> None:
    clock = _source(real_time_factor=50.0)
    taken, published = _run_tick(clock, 2 * MS)  # 2 ms of wall time: 100 ms simulated
    assert taken == 50
    assert clock.physics_ns == START_NS - DELAY_NS + 100 * MS
    # the clock (physics + delay) once per period, on the step that reaches it
    assert published == [START_NS + k * PERIOD_NS for k in range(1, 11)]


def test_a_fraction_of_a_step_carries_over_to_the_next_tick() -> None:
    clock = _source(real_time_factor=1.0)
    assert _run_tick(clock, 3 * MS)[0] == 1  # 3 ms: one 2 ms step, 1 ms left
    assert _run_tick(clock, 4 * MS)[0] == 1  # 1 + 1 ms
    assert _run_tick(clock, 5 * MS)[0] == 0
    assert clock.physics_ns == START_NS - DELAY_NS + 2 * DT_NS


def test_a_stalled_tick_catches_up_at_most_max_tick_wall_time() -> None:
    clock = _source(real_time_factor=2.0)
    taken, _ = _run_tick(clock, 10 * MAX_TICK_WALL_NS)
    assert taken == 2 * MAX_TICK_WALL_NS // DT_NS


def test_batches_are_bounded() -> None:
    clock = _source(real_time_factor=100.0)
    clock.begin_tick(MAX_TICK_WALL_NS, None)  # 10 s simulated: 5000 steps due
    assert clock.next_steps(None, MAX_TICK_WALL_NS) == MAX_BATCH_STEPS


def test_lockstep_waits_for_the_first_command_however_long() -> None:
    clock = _source(lockstep=True, lockstep_timeout_ns=500 * MS, real_time_factor=10.0)
    wall_ns = 0
    for _ in range(100):  # 10 s of wall time without a command
        wall_ns += 100 * MS
        taken, published = _run_tick(clock, wall_ns)
        assert taken == 0
        # the held clock is repeated for nodes that start now
        assert published == [START_NS]
    assert clock.physics_ns == START_NS - DELAY_NS
    # a command stamped at the physics time releases exactly one step: no catching up
    clock.note_command(wall_ns)
    taken, _ = _run_tick(clock, wall_ns + 100 * MS, newest_ns=clock.physics_ns)
    assert taken == 1


def test_lockstep_steps_up_to_the_newest_stamp_then_holds() -> None:
    clock = _source(lockstep=True, lockstep_timeout_ns=500 * MS, real_time_factor=50.0)
    first_ns = clock.physics_ns
    newest_ns = first_ns + 7 * MS  # covers the steps starting at 0, 2, 4, 6 ms
    clock.note_command(0)
    taken, _ = _run_tick(clock, 10 * MS, newest_ns)
    assert taken == 4
    assert clock.held
    # held time is not caught up: a newer command releases what it covers only
    clock.note_command(20 * MS)
    taken, _ = _run_tick(clock, 20 * MS, newest_ns + 10 * MS)
    assert taken == 5


def test_lockstep_runs_free_once_the_stream_went_silent() -> None:
    clock = _source(lockstep=True, lockstep_timeout_ns=500 * MS, real_time_factor=1.0)
    clock.note_command(0)
    newest_ns = clock.physics_ns
    assert _run_tick(clock, 100 * MS, newest_ns)[0] == 1  # then held
    assert _run_tick(clock, 400 * MS, newest_ns)[0] == 0
    taken, _ = _run_tick(clock, 500 * MS, newest_ns)  # 500 ms without a command
    assert taken == MAX_TICK_WALL_NS // DT_NS  # this tick's wall time, stepped in full


def test_a_follower_steps_to_the_time_read_minus_the_delay() -> None:
    now_ns = 5_000 * MS
    clock = SimClock(DT_NS, PERIOD_NS, DELAY_NS, clock_ns=now_ns, wall_ns=0)
    assert _run_tick(clock, 0, now_ns=now_ns + 20 * MS) == (10, [])
    # a raise of the delay holds the physics, a cut lets it catch up
    clock.delay_ns = 30 * MS
    assert _run_tick(clock, 0, now_ns=now_ns + 30 * MS)[0] == 0
    clock.delay_ns = 0
    assert _run_tick(clock, 0, now_ns=now_ns + 30 * MS)[0] == 10
    assert clock.physics_ns == now_ns + 30 * MS


def test_the_published_clock_never_runs_back_after_a_delay_cut() -> None:
    clock = _source(real_time_factor=1.0)
    _, published = _run_tick(clock, 20 * MS)
    assert published == [START_NS + PERIOD_NS, START_NS + 2 * PERIOD_NS]
    clock.delay_ns = 0  # physics + delay is now 10 ms behind the clock published
    _, published = _run_tick(clock, 40 * MS)
    assert published == [START_NS + 3 * PERIOD_NS]
    assert all(b > a for a, b in itertools.pairwise(published))
