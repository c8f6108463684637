"""LossTally: the newest total per topic, into custom_data and the summary phrase."""

import json

from flexlink_tools.loss_tally import LossTally


def test_totals_summary_and_custom_data() -> None:
    tally = LossTally()
    tally.add_topic('/a', reported=True)
    tally.add_topic('/b', reported=True)
    tally.add_topic('/c', reported=False)
    assert tally.summary() == ('(none reported lost before reaching the recorder); '
                               'loss not reported for /c')
    tally.update('/a', 5)
    tally.update('/a', 3)  # an older event arriving late never lowers the total
    tally.update('/b', 2)
    assert tally.known == {'/a': 5, '/b': 2}
    assert tally.summary().startswith('(7 lost before reaching the recorder: /a 5, /b 2)')
    data = tally.custom_data()
    assert data['messages_lost'] == '7'
    assert json.loads(data['messages_lost_by_topic']) == {'/a': 5, '/b': 2}
