"""Log times for a recorder on a clock that moves in steps, such as /clock (pure).

With ``use_sim_time`` a node's clock only changes when a /clock message arrives (50-100 Hz in
flexlink), so the receive times of a 500 Hz topic come in runs of 5-10 equal values, each up to
a clock period after the message's stamp. Jazzy's ``ros2 bag record --use-sim-time`` logs that
staircase as it is (``node->now()`` in the subscription callback, rosbag2_transport
recorder.cpp); viewers whose x axis is the log time (PlotJuggler, Foxglove) then draw every run
at one instant. :class:`LogClock` logs instead the clock's last step extrapolated along the
steady (wall) clock at the rate the clock has been running at:

    t_log = t_k + min(r * (w - w_k), t_k - t_(k-1)),   r = (t_k - t_(k-m)) / (w_k - w_(k-m))

where ``(t_k, w_k)`` is the newest step (clock reading, steady time at which it was seen),
``r`` the clock's rate over the last ``m`` steps [-] (the real-time factor of a simulation)
and the ``min`` caps the extrapolation at one step of the clock, so that a clock that pauses
(a lockstep simulation waiting for input) is not run past. The result is kept monotonic
(never below the previous log time), so a step that lands below an extrapolation holds the
log time until the clock catches up. A clock that jumps backwards (a restarted simulation, a
looped replay) starts the estimate afresh: the log time follows it back, as the node's clock
did. Log times stay within one clock step of the node's clock.
"""

from collections import deque

#: Steps over which the clock's rate is measured [-]: 0.1-0.2 s of a 50-100 Hz /clock, long
#: enough to average the jitter of single step arrivals, short enough to follow a change of
#: the real-time factor within a fraction of a second.
RATE_WINDOW_STEPS = 10


class LogClock:
    """Smooth, monotonic log times [ns] from a stepping clock and a steady clock.

    Parameters
    ----------
    window_steps : int
        Steps over which the clock's rate is measured [-], >= 1.

    Raises
    ------
    ValueError
        If ``window_steps`` < 1.
    """

    def __init__(self, window_steps: int = RATE_WINDOW_STEPS) -> None:
        if window_steps < 1:
            msg = f'window_steps must be >= 1, got {window_steps!r}'
            raise ValueError(msg)
        self._steps: deque[tuple[int, int]] = deque(maxlen=window_steps + 1)
        self._last_ns: int | None = None

    def step(self, clock_ns: int, steady_ns: int) -> None:
        """Note that the clock reads ``clock_ns`` [ns] from steady time ``steady_ns`` [ns] on.

        A reading equal to the newest step is no step; a reading below it restarts the
        estimate (the clock went back).
        """
        if self._steps:
            newest_ns = self._steps[-1][0]
            if clock_ns == newest_ns:
                return
            if clock_ns < newest_ns:
                self._steps.clear()
                self._last_ns = None
        self._steps.append((clock_ns, steady_ns))

    def stamp(self, clock_ns: int, steady_ns: int) -> int:
        """Return the log time [ns] of a message received now.

        Parameters
        ----------
        clock_ns : int
            The node's clock now [ns] (the newest /clock reading with sim time).
        steady_ns : int
            The steady clock now [ns].
        """
        self.step(clock_ns, steady_ns)
        base_ns, base_steady_ns = self._steps[-1]
        log_ns = base_ns
        if len(self._steps) >= 2:
            first_ns, first_steady_ns = self._steps[0]
            span_steady_ns = base_steady_ns - first_steady_ns
            if span_steady_ns > 0:
                rate = (base_ns - first_ns) / span_steady_ns
                ahead_ns = rate * max(0, steady_ns - base_steady_ns)
                log_ns += int(min(ahead_ns, base_ns - self._steps[-2][0]))
        if self._last_ns is not None:
            log_ns = max(log_ns, self._last_ns)
        self._last_ns = log_ns
        return log_ns
