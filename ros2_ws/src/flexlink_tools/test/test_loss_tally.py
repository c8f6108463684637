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


def test_the_totals_are_read_back_from_a_closed_bag(tmp_path) -> None:
    from flexlink_tools.bag_writer import BagWriter
    from flexlink_tools.loss_tally import lost_by_topic

    tally = LossTally()
    tally.add_topic('/zv/link_state', reported=True)
    tally.update('/zv/link_state', 135)
    writer = BagWriter(tmp_path / 'lossy')
    writer.custom_data.update(tally.custom_data())
    folder = writer.close()
    assert lost_by_topic(folder) == {'/zv/link_state': 135}
    plain = BagWriter(tmp_path / 'plain').close()  # a writer that adds no totals
    assert lost_by_topic(plain) == {}
