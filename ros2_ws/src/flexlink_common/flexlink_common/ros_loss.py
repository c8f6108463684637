"""Subscriptions' lost-message totals, read from rmw's message-lost event without arming it.

rmw's ``RMW_EVENT_MESSAGE_LOST`` gives the total count of a subscription's messages that the
middleware knows it never delivered (Fast DDS: the sequence-number gaps it sees). rclpy's way
to read it, an event callback (``SubscriptionEventCallbacks(message_lost=...)``) that the
executor serves, can freeze a node for good under rmw_fastrtps 8.4 (Jazzy), as two locks are
taken in opposite orders:

- the executor arms the event's on-new-event callback, and from then on Fast DDS's receive
  thread, holding the DataReader's mutex when it finds a gap, calls into rmw
  (``on_sample_lost`` -> ``RMWSubscriptionEvent::update_sample_lost``), which takes the rmw
  event's mutex;
- the EventsExecutor takes the event once per callback, and a take after the first of a
  series holds the rmw event's mutex while it asks the DataReader for its status
  (``take_event`` -> ``DataReaderImpl::get_sample_lost_status``), which takes the reader's.

Seen: a recorder given bursts of best-effort 32 kB messages, some lost, stopped in about one
run in a hundred with one thread in each of those two calls, and only SIGKILL ended it. An
upstream rmw_fastrtps change titled "Fix deadlock in take_event and set_on_new_event_callback"
fixes it after 8.4.3, the newest Jazzy release here.

So the event is created here and never given to an executor: with no callback armed, rmw does
not ask Fast DDS for sample-lost callbacks (the DataReader listener's status mask leaves it
out), the receive thread never takes the rmw event's mutex, and a take only reads the
DataReader's status. :class:`LossWatch` takes each watched event on a steady timer of its node
(``LOSS_POLL_PERIOD_S``), or when its node calls :meth:`LossWatch.poll` from a periodic timer
it has anyway (each wake-up of an idle node costs it more than the takes: shaper_node idle used
1.2 % of a core without the watch, 1.8 % with a 10 Hz timer of its own for it, 1.4 % polled from
its 20 Hz look for stranded inputs; 30 s each), and hands a total that grew to
its callback; a node that reports its totals at the end (the recorder's summary) polls once
more first.
"""

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.event_handler import QoSSubscriptionEventType, UnsupportedEventTypeError
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.subscription import Subscription

#: Period of the look at the watched totals [s]: a loss reaches the node's counters (status,
#: warnings) within it; each look is one take per watched subscription.
LOSS_POLL_PERIOD_S = 0.1


@dataclass
class _Watched:
    subscription: Subscription
    event: Any  # rclpy's EventHandle for RCL_SUBSCRIPTION_MESSAGE_LOST (unannotated)
    on_lost: Callable[[int], None]
    total: int = 0


class LossWatch:
    """The lost-message totals of a node's subscriptions, polled on a steady timer or by the node.

    ``on_lost(total)`` gets a subscription's total lost [messages] since it was created, each
    time a poll finds it grew. :meth:`unwatch` before destroying a watched subscription, and
    :meth:`destroy` before destroying the node (the events hold their subscriptions).
    """

    def __init__(self, node: Node, period_s: float | None = LOSS_POLL_PERIOD_S) -> None:
        """Watch on a steady timer of ``period_s`` [s]; None: the node calls :meth:`poll`."""
        self._watched: list[_Watched] = []
        self._timer = None if period_s is None else node.create_timer(
            period_s, self.poll, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def watch(self, subscription: Subscription, on_lost: Callable[[int], None]) -> bool:
        """Watch ``subscription``'s lost messages; False if its rmw does not report them."""
        try:
            with subscription.handle:
                event = _rclpy.EventHandle(
                    subscription.handle, QoSSubscriptionEventType.RCL_SUBSCRIPTION_MESSAGE_LOST)
        except UnsupportedEventTypeError:
            return False
        self._watched.append(_Watched(subscription, event, on_lost))
        return True

    @property
    def watched_topics(self) -> list[str]:
        """The topic names of the watched subscriptions, in the order they were watched."""
        return [w.subscription.topic_name for w in self._watched]

    def poll(self) -> None:
        """Take every watched event; call ``on_lost`` with each total that grew."""
        for watched in self._watched:
            with watched.event:
                info = watched.event.take_event()
            if info is not None and int(info.total_count) > watched.total:
                watched.total = int(info.total_count)
                watched.on_lost(watched.total)

    def unwatch(self, subscription: Subscription) -> None:
        """Stop watching ``subscription`` (polled once more first) and destroy its event."""
        self.poll()
        for watched in [w for w in self._watched if w.subscription is subscription]:
            self._watched.remove(watched)
            watched.event.destroy_when_not_in_use()

    def destroy(self) -> None:
        """Stop the timer and destroy every event, the node's destroy_node's first step."""
        if self._timer is not None:
            self._timer.cancel()
        for watched in self._watched:
            watched.event.destroy_when_not_in_use()
        self._watched.clear()
