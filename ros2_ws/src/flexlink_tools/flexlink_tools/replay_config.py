"""Parameters of the replay node and its publication schedule (pure)."""

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from flexlink_common.param_table import ParamSpec, check_table, field_defaults

from flexlink_tools.errors import ToolConfigError
from flexlink_tools.topic_names import namespace_error, split_topic_list

NS_PER_S = 1_000_000_000
MAX_RATE = 1000.0  # fastest replay [-]: beyond it the schedule is only the message order
#: /clock rates a replay may publish at [Hz] (0: none), as ``ros2 bag play --clock``.
CLOCK_RATE_BOUNDS_HZ = (1.0, 1000.0)


@dataclass(frozen=True)
class ReplayConfig:
    """What the replay publishes and how fast; see `PARAMS`.

    Raises
    ------
    ToolConfigError
        If a value is out of its `PARAMS` row's bounds (`check_table`), ``bag`` is blank,
        ``target_namespace`` is not a ROS namespace (`topic_names.namespace_error`), or
        ``clock_rate_hz`` is neither 0 nor a /clock rate; the message starts with the name.
    """

    bag: str = ''
    rate: float = 1.0
    topics: str = ''
    target_namespace: str = ''
    wait_for_subscribers_s: float = 10.0
    clock_rate_hz: float = 0.0

    def __post_init__(self) -> None:
        if not self.bag.strip():
            msg = 'bag must be set: the bag folder to replay'
            raise ToolConfigError(msg)
        check_table(PARAMS, self, ToolConfigError)
        if error := namespace_error(self.target_namespace):
            msg = f'target_namespace: {error}'
            raise ToolConfigError(msg)
        low, high = CLOCK_RATE_BOUNDS_HZ
        if not (self.clock_rate_hz == 0.0 or low <= self.clock_rate_hz <= high):
            msg = (f'clock_rate_hz must be 0 (no /clock) or in [{low}, {high}] [Hz], got '
                   f'{self.clock_rate_hz!r}')
            raise ToolConfigError(msg)

    @property
    def topic_names(self) -> tuple[str, ...] | None:
        """The topics to replay, as ``match_topics`` takes them; None for all."""
        return split_topic_list(self.topics) or None


_DEFAULTS = field_defaults(ReplayConfig)

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec('bag', _DEFAULTS['bag'], 'Bag folder to replay (rosbag2, MCAP storage).',
              read_only=True),
    ParamSpec('rate', _DEFAULTS['rate'],
              'Speed factor: 2 replays twice as fast as recorded.', '', 0.001, MAX_RATE,
              read_only=True),
    ParamSpec('topics', _DEFAULTS['topics'],
              'Topics to replay, separated by spaces or commas, matched by their last '
              "components ('cmd_accel_raw'); empty: all.", read_only=True),
    ParamSpec('target_namespace', _DEFAULTS['target_namespace'],
              "Publish every topic in this namespace instead of its recorded one ('/ei': "
              "'/zv/cmd_accel_raw' -> '/ei/cmd_accel_raw'); empty: as recorded.",
              read_only=True),
    ParamSpec('wait_for_subscribers_s', _DEFAULTS['wait_for_subscribers_s'],
              'Wait this long for a subscriber on every topic before starting.', 's',
              0.0, 3600.0, read_only=True),
    ParamSpec('clock_rate_hz', _DEFAULTS['clock_rate_hz'],
              'Publish /clock at this rate of wall time, reading the bag time the replay has '
              'reached (as ros2 bag play --clock), for nodes with use_sim_time; 0: none.',
              'Hz', 0.0, CLOCK_RATE_BOUNDS_HZ[1], read_only=True,
              constraints=f'0 or in [{CLOCK_RATE_BOUNDS_HZ[0]}, {CLOCK_RATE_BOUNDS_HZ[1]}]'),
)


def schedule_s(log_times_ns: npt.ArrayLike, rate: float) -> npt.NDArray[np.float64]:
    """Wall-clock offsets at which to publish recorded messages, from the first one.

    Parameters
    ----------
    log_times_ns : array_like of int
        Recorded log times [ns], shape (n,), in log order.
    rate : float
        Speed factor [-], > 0.

    Returns
    -------
    numpy.ndarray
        Offsets [s], shape (n,): ``(t_i - t_0) / rate``; integer nanoseconds are subtracted
        before the conversion so that long recordings keep their sub-microsecond spacing.
    """
    t = np.asarray(log_times_ns, dtype=np.int64)
    if t.size == 0:
        return np.zeros(0)
    offsets_s: npt.NDArray[np.float64] = (t - t[0]).astype(np.float64) / NS_PER_S / rate
    return offsets_s


def timeline(offsets_s: npt.ArrayLike, clock_rate_hz: float) -> list[tuple[float, int]]:
    """Merge the message offsets with /clock ticks into one publication order.

    Parameters
    ----------
    offsets_s : array_like
        Wall-clock offsets of the messages from the first one [s], ascending (`schedule_s`).
    clock_rate_hz : float
        /clock rate [Hz]; 0 for none.

    Returns
    -------
    list of (float, int)
        (offset [s], message index), ascending in offset; index -1 is a /clock tick. Ticks
        come every 1 / `clock_rate_hz` from 0 until the last message's offset is covered, a
        tick before the message at the same offset (the clock never lags the messages).
    """
    offsets = np.asarray(offsets_s, dtype=np.float64)
    events = [(float(o), k) for k, o in enumerate(offsets)]
    if clock_rate_hz > 0.0 and offsets.size:
        ticks = int(np.ceil(offsets[-1] * clock_rate_hz - 1e-9)) + 1
        events += [(k / clock_rate_hz, -1) for k in range(ticks)]
    return sorted(events)
