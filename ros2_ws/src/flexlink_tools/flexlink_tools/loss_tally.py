"""What the middleware reported lost before the recorder's callbacks, per topic (pure).

rmw's ``message_lost`` event carries ``total_count``, the messages of a subscription the
middleware knows it never delivered (Fast DDS: the sequence-number gaps of a best-effort
topic; it does not report samples that a full KEEP_LAST queue overwrote). The tally keeps the
newest total of each topic, for the recorder's summary line and ``metadata.yaml``;
`lost_by_topic` reads them back from a closed bag.
"""

import json
from pathlib import Path

import yaml

#: ``custom_data`` keys of metadata.yaml (rosbag2 v9: a map of strings).
LOST_KEY = 'messages_lost'
LOST_BY_TOPIC_KEY = 'messages_lost_by_topic'


class LossTally:
    """Lost-message totals per topic [messages]; None for a topic whose loss is unknown."""

    def __init__(self) -> None:
        self._lost: dict[str, int | None] = {}

    def add_topic(self, topic: str, reported: bool) -> None:
        """Start counting ``topic``; ``reported`` is False if its rmw cannot report loss."""
        self._lost[topic] = 0 if reported else None

    def update(self, topic: str, total_count: int) -> None:
        """Take a ``message_lost`` event's ``total_count`` [messages] (the newest total)."""
        self._lost[topic] = max(self._lost.get(topic) or 0, int(total_count))

    @property
    def known(self) -> dict[str, int]:
        """The totals of the topics whose loss is reported [messages]."""
        return {t: n for t, n in self._lost.items() if n is not None}

    def custom_data(self) -> dict[str, str]:
        """``messages_lost``: the total; ``messages_lost_by_topic``: a JSON object of totals."""
        return {LOST_KEY: str(sum(self.known.values())),
                LOST_BY_TOPIC_KEY: json.dumps(self.known)}

    def summary(self) -> str:
        """One parenthesised phrase for the recorder's last line."""
        known = self.known
        total = sum(known.values())
        text = (f'({total} lost before reaching the recorder: '
                + ', '.join(f'{t} {n}' for t, n in known.items() if n) + ')') if total \
            else '(none reported lost before reaching the recorder)'
        unknown = sorted(t for t, n in self._lost.items() if n is None)
        return text + (f'; loss not reported for {", ".join(unknown)}' if unknown else '')


def lost_by_topic(bag: Path) -> dict[str, int]:
    """Return the totals a recorder wrote into the ``metadata.yaml`` of ``bag`` [messages].

    Parameters
    ----------
    bag : Path
        A bag folder the recorder closed.

    Returns
    -------
    dict of str to int
        Lost messages by full topic name; {} for a bag without the totals (another writer).
    """
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    custom = info.get('custom_data') or {}
    return {str(t): int(n) for t, n in json.loads(custom.get(LOST_BY_TOPIC_KEY, '{}')).items()}
