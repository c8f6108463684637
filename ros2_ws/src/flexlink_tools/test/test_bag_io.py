"""Pure bag round trips: rosbags-written bags read back, BagWriter bags, killed-bag recovery."""

import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from flexlink_tools import bag_types
from flexlink_tools.bag_reader import (
    accel_arrays,
    bag_topics,
    last_message,
    link_state_arrays,
    read_bag,
    read_raw,
)
from flexlink_tools.bag_recover import recover_bag, stream_counts
from flexlink_tools.bag_writer import DEFAULT_FLUSH_PERIOD_S, BagWriter, qos_dict
from flexlink_tools.errors import BagError
from rosbags.rosbag2 import StoragePlugin, Writer

LINK = 'flexlink_msgs/msg/LinkState'
STATUS = 'flexlink_msgs/msg/ShaperStatus'
ACCEL = 'geometry_msgs/msg/AccelStamped'
CLOCK = 'rosgraph_msgs/msg/Clock'
N = 50
DT_NS = 2_000_000  # 500 Hz


def _store():
    bag_types.ensure_type(LINK)  # registered from the installed .msg files
    return bag_types.typestore()


def _time(store, ns: int):
    return store.types['builtin_interfaces/msg/Time'](sec=ns // 10**9, nanosec=ns % 10**9)


def _header(store, ns: int):
    return store.types['std_msgs/msg/Header'](stamp=_time(store, ns), frame_id='fork_base')


def link_state(store, k: int):
    ns = 10**9 + k * DT_NS
    return store.types[LINK](
        header=_header(store, ns), base_position=0.1 * k, base_velocity=0.2 * k,
        base_acceleration=0.3 * k, base_force=0.4 * k, tip_deflection=-1e-3 * k,
        tip_velocity=1e-4 * k, modal_coordinates=np.zeros(2), modal_velocities=np.zeros(2),
        natural_frequencies=np.array([1.0 - 0.001 * k, 6.0]), critical_acceleration=20.0,
        stable=k % 2 == 0)


def accel(store, k: int):
    vec = store.types['geometry_msgs/msg/Vector3']
    acc = store.types['geometry_msgs/msg/Accel'](linear=vec(x=float(k), y=1.0, z=2.0),
                                                  angular=vec(x=3.0, y=4.0, z=5.0))
    return store.types[ACCEL](header=_header(store, 10**9 + k * DT_NS), accel=acc)


def status(store, k: int):
    return store.types[STATUS](
        header=_header(store, 10**9 + k * DT_NS), shaper_type='zv', enabled=True,
        design_frequencies=np.array([1.0]), damping_ratios=np.array([0.01]),
        vibration_tolerance=0.05, amplitudes=np.array([0.5, 0.5]), times=np.array([0.0, 0.5]),
        duration=0.5, accepted_inputs=k, rejected_inputs=0, rejected_parameter_changes=0,
        last_rejection='', far_stamped_inputs=0, clock_waiting=False, lost_inputs=0,
        scheduled=False, scheduled_frequencies=np.zeros(0), clamped_commands=0, velocity_trims=0)


def write_run(path: Path, namespaces=('/zv',)) -> Path:
    """A bag with link_state, cmd_accel, shaper_status per namespace and a /clock topic."""
    store = _store()
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = []
        for ns in namespaces:
            conns += [(writer.add_connection(f'{ns}/link_state', LINK, typestore=store),
                       link_state),
                      (writer.add_connection(f'{ns}/cmd_accel', ACCEL, typestore=store), accel),
                      (writer.add_connection(f'{ns}/shaper_status', STATUS, typestore=store),
                       status)]
        clock = writer.add_connection('/clock', CLOCK, typestore=store)
        for k in range(N):
            log_ns = 5 * 10**9 + k * DT_NS  # receive time differs from the stamps
            for conn, make in conns:
                writer.write(conn, log_ns, store.serialize_cdr(make(store, k), conn.msgtype))
            clk = store.types[CLOCK](clock=_time(store, log_ns))
            writer.write(clock, log_ns, store.serialize_cdr(clk, CLOCK))
    return path


@pytest.fixture(scope='module')
def run_bag(tmp_path_factory) -> Path:
    return write_run(tmp_path_factory.mktemp('bags') / 'run')


def test_reads_every_topic_with_times(run_bag) -> None:
    bag = read_bag(run_bag)
    assert set(bag) == {'/zv/link_state', '/zv/cmd_accel', '/zv/shaper_status', '/clock'}
    link = bag['/zv/link_state']
    assert link.msgtype == LINK
    assert len(link) == N
    np.testing.assert_allclose(link.log_time_s, 5.0 + np.arange(N) * DT_NS / 1e9, rtol=0,
                               atol=1e-12)
    np.testing.assert_allclose(link.stamp_s, 1.0 + np.arange(N) * DT_NS / 1e9, rtol=0,
                               atol=1e-12)
    clock = bag['/clock']
    np.testing.assert_array_equal(clock.stamp_s, clock.log_time_s)  # no header


def test_bag_topics_without_messages(run_bag) -> None:
    assert bag_topics(run_bag, ['link_state', '/clock']) == {'/zv/link_state': LINK,
                                                              '/clock': CLOCK}
    assert len(bag_topics(run_bag)) == 4


def test_link_state_arrays(run_bag) -> None:
    arrays = link_state_arrays(read_bag(run_bag, ['link_state'])['/zv/link_state'])
    k = np.arange(N)
    np.testing.assert_allclose(arrays['base_acceleration_mps2'], 0.3 * k)
    np.testing.assert_allclose(arrays['tip_deflection_m'], -1e-3 * k)
    np.testing.assert_allclose(arrays['base_force_n'], 0.4 * k)
    assert arrays['natural_frequencies_hz'].shape == (N, 2)
    np.testing.assert_allclose(arrays['natural_frequencies_hz'][:, 0], 1.0 - 0.001 * k)
    assert arrays['stable'].dtype == bool
    np.testing.assert_array_equal(arrays['stable'], k % 2 == 0)
    np.testing.assert_allclose(arrays['critical_acceleration_mps2'], 20.0)
    np.testing.assert_allclose(arrays['time_s'], 1.0 + k * DT_NS / 1e9)


def test_accel_arrays_and_last_status(run_bag) -> None:
    bag = read_bag(run_bag, ['zv/cmd_accel', '/zv/shaper_status'])
    arrays = accel_arrays(bag['/zv/cmd_accel'])
    assert arrays['accel_mps2'].shape == (N, 6)
    np.testing.assert_allclose(arrays['accel_mps2'][:, 0], np.arange(N))
    np.testing.assert_allclose(arrays['accel_mps2'][7, 1:], [1, 2, 3, 4, 5])
    assert last_message(bag['/zv/shaper_status']).accepted_inputs == N - 1


def test_wrong_type_for_arrays_is_a_bag_error(run_bag) -> None:
    bag = read_bag(run_bag, ['cmd_accel'])
    with pytest.raises(BagError, match='AccelStamped, expected flexlink_msgs/msg/LinkState'):
        link_state_arrays(bag['/zv/cmd_accel'])


def test_unknown_and_ambiguous_topics(tmp_path, run_bag) -> None:
    with pytest.raises(BagError, match=r"unknown topic 'tip'.*/zv/link_state"):
        read_bag(run_bag, ['tip'])
    two = write_run(tmp_path / 'two', namespaces=('/zv', '/ei'))
    with pytest.raises(BagError, match="ambiguous topic 'link_state'"):
        read_bag(two, ['link_state'])
    assert len(read_bag(two, ['ei/link_state'])['/ei/link_state']) == N


def _one_line(err: pytest.ExceptionInfo) -> str:
    text = str(err.value)
    assert '\n' not in text
    return text


def test_missing_and_not_a_bag(tmp_path) -> None:
    with pytest.raises(BagError, match='no such bag') as err:
        read_bag(tmp_path / 'nothing')
    _one_line(err)
    (tmp_path / 'empty').mkdir()
    with pytest.raises(BagError, match='not a rosbag2 bag'):
        read_bag(tmp_path / 'empty')


def test_unfinished_bag_points_at_recovery(tmp_path, run_bag) -> None:
    bag = tmp_path / 'killed'
    shutil.copytree(run_bag, bag)
    (bag / 'metadata.yaml').unlink()
    with pytest.raises(BagError, match=r'unfinished bag.*bag-recover') as err:
        read_bag(bag)
    _one_line(err)


@pytest.mark.parametrize('damage', ['truncate', 'garbage'])
def test_truncated_or_corrupt_bag(tmp_path, run_bag, damage) -> None:
    bag = tmp_path / 'broken'
    shutil.copytree(run_bag, bag)
    mcap = next(bag.glob('*.mcap'))
    data = mcap.read_bytes()
    if damage == 'truncate':
        mcap.write_bytes(data[:len(data) // 2])
    else:
        mcap.write_bytes(data[:100] + bytes(len(data) - 100))
    with pytest.raises(BagError, match='corrupt or truncated') as err:
        read_bag(bag)
    _one_line(err)


# ---------------------------------------------------------------- BagWriter

def raw_records(bag: Path) -> list[tuple[str, str, int, bytes]]:
    """(topic, type, log time [ns], CDR bytes) of every message, in log-time order."""
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        return [(c.topic, c.msgtype, t, bytes(d)) for c, t, d in reader.messages()]


class FakeClock:
    def __init__(self) -> None:
        self.now_s = 0.0

    def __call__(self) -> float:
        return self.now_s


def start_writer(folder: Path, records, clock=None) -> tuple[BagWriter, dict[str, int]]:
    """A BagWriter with one channel per topic of ``records`` (reliable depth 100 offered)."""
    writer = BagWriter(folder, clock=clock or FakeClock())
    channels = {}
    for topic, msgtype, _, _ in records:
        if topic not in channels:
            channels[topic] = writer.add_topic(topic, bag_types.type_info(msgtype),
                                               [qos_dict(depth=100)])
    return writer, channels


def write_all(writer: BagWriter, channels: dict[str, int], records) -> None:
    for topic, _, log_ns, data in records:
        writer.write(channels[topic], log_ns, data)


def streamed_messages(mcap_file: Path) -> int:
    """Messages a streaming reader finds in a (possibly unfinished) MCAP file."""
    return sum(stream_counts(mcap_file).values())


@pytest.fixture(scope='module')
def records(run_bag):
    return raw_records(run_bag)


@pytest.fixture(scope='module')
def written_bag(tmp_path_factory, records) -> Path:
    writer, channels = start_writer(tmp_path_factory.mktemp('writer') / 'copy', records)
    write_all(writer, channels, records)
    return writer.close()


def test_bag_writer_keeps_bytes_and_times(written_bag, records, run_bag) -> None:
    assert raw_records(written_bag) == records
    original = link_state_arrays(read_bag(run_bag)['/zv/link_state'])
    copied = link_state_arrays(read_bag(written_bag)['/zv/link_state'])
    for key, value in original.items():
        np.testing.assert_array_equal(copied[key], value, err_msg=key)


def test_read_raw_gives_the_stored_bytes_and_qos(written_bag, records) -> None:
    raw = read_raw(written_bag, ['link_state', 'clock'])
    assert raw.msgtypes == {'/zv/link_state': LINK, '/clock': CLOCK}
    wanted = [(t, ns, d) for t, _, ns, d in records if t in raw.msgtypes]
    assert [(m.topic, m.log_time_ns, m.data) for m in raw.messages] == wanted
    assert raw.offered_qos['/zv/link_state'][0]['reliability'] == 'reliable'


def test_bag_writer_metadata_yaml(written_bag, records) -> None:
    info = yaml.safe_load((written_bag / 'metadata.yaml').read_text())
    info = info['rosbag2_bagfile_information']
    assert info['version'] == 9
    assert info['storage_identifier'] == 'mcap'
    assert info['relative_file_paths'] == ['copy_0.mcap']
    assert info['message_count'] == len(records)
    assert info['starting_time']['nanoseconds_since_epoch'] == records[0][2]
    assert info['duration']['nanoseconds'] == records[-1][2] - records[0][2]
    topics = {t['topic_metadata']['name']: t for t in info['topics_with_message_count']}
    link = topics['/zv/link_state']
    assert link['message_count'] == N
    assert link['topic_metadata']['type_description_hash'] == bag_types.type_info(LINK).rihs01
    assert link['topic_metadata']['type_description_hash'].startswith('RIHS01_')
    qos = link['topic_metadata']['offered_qos_profiles'][0]
    assert (qos['reliability'], qos['history'], qos['depth']) == ('reliable', 'keep_last', 100)


def test_bag_writer_mcap_layout_for_other_readers(written_bag) -> None:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with (written_bag / 'copy_0.mcap').open('rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        assert summary.chunk_indexes, 'not chunked'
        assert all(c.message_index_offsets for c in summary.chunk_indexes), 'no message indexes'
        assert {c.compression for c in summary.chunk_indexes} == {'zstd'}
        schemas = {s.name: s for s in summary.schemas.values()}
        link_schema = schemas[LINK]
        assert link_schema.encoding == 'ros2msg'
        assert '=' * 80 + '\nMSG: std_msgs/Header' in link_schema.data.decode()
        for channel in summary.channels.values():
            assert channel.message_encoding == 'cdr'
            assert channel.metadata['topic_type_hash'].startswith('RIHS01_')
            assert 'reliability: reliable' in channel.metadata['offered_qos_profiles']
        assert [m.name for m in reader.iter_metadata()] == ['rosbag2']
        decoded = [(ch.topic, msg) for _, ch, _, msg in reader.iter_decoded_messages()]
    link = [m for topic, m in decoded if topic == '/zv/link_state']
    np.testing.assert_allclose([m.base_acceleration for m in link], 0.3 * np.arange(N))
    assert list(link[3].natural_frequencies) == [1.0 - 0.003, 6.0]


def test_bag_writer_refuses_an_existing_folder(tmp_path) -> None:
    folder = tmp_path / 'taken'
    folder.mkdir()
    (folder / 'keep.txt').write_text('mine')
    with pytest.raises(BagError, match='exists already'):
        BagWriter(folder)
    assert [p.name for p in folder.iterdir()] == ['keep.txt']
    with pytest.raises(BagError, match=r'^flush_period_s must be > 0'):
        BagWriter(tmp_path / 'new', flush_period_s=0.0)


def test_bag_writer_flushes_within_the_period(tmp_path, records) -> None:
    clock = FakeClock()
    writer, channels = start_writer(tmp_path / 'live', records, clock)
    mcap_file = writer.mcap_path
    write_all(writer, channels, records[:10])
    assert streamed_messages(mcap_file) == 0  # still in the open chunk
    clock.now_s = DEFAULT_FLUSH_PERIOD_S
    write_all(writer, channels, records[10:11])  # due: this write flushes the chunk
    assert streamed_messages(mcap_file) == 11
    assert writer.flush_if_due() is False
    clock.now_s += DEFAULT_FLUSH_PERIOD_S
    write_all(writer, channels, records[11:20])
    assert streamed_messages(mcap_file) == 12
    assert writer.flush_if_due() is False
    clock.now_s += DEFAULT_FLUSH_PERIOD_S
    assert writer.flush_if_due() is True  # the timer path, when messages stop
    assert streamed_messages(mcap_file) == 20
    writer.close()


# ---------------------------------------------------------------- recovery

def killed_bag(tmp_path: Path, records, flushed_chunks: int, unflushed: int) -> Path:
    """What a SIGKILL leaves: ``flushed_chunks`` chunks on disk, ``unflushed`` messages lost.

    The folder is copied while the writer is still open, as the OS holds it at the kill.
    """
    clock = FakeClock()
    writer, channels = start_writer(tmp_path / 'live', records, clock)
    per_chunk = (len(records) - unflushed) // flushed_chunks
    for i in range(flushed_chunks):
        write_all(writer, channels, records[i * per_chunk:(i + 1) * per_chunk])
        clock.now_s += DEFAULT_FLUSH_PERIOD_S
        writer.flush_if_due()
    write_all(writer, channels, records[flushed_chunks * per_chunk:])
    killed = tmp_path / 'killed'
    shutil.copytree(writer.folder, killed)
    writer.close()
    (killed / 'live_0.mcap').rename(killed / 'killed_0.mcap')
    return killed


def test_recover_keeps_every_flushed_message(tmp_path, records) -> None:
    killed = killed_bag(tmp_path, records, flushed_chunks=3, unflushed=20)
    before = (killed / 'killed_0.mcap').read_bytes()
    with pytest.raises(BagError, match='unfinished bag'):
        read_bag(killed)
    report = recover_bag(killed)
    kept = len(records) - 20 - (len(records) - 20) % 3
    assert report.message_count == kept
    assert report.output == tmp_path / 'killed-recovered'
    assert report.stopped_at
    assert raw_records(report.output) == records[:kept]
    assert len(read_bag(report.output)['/zv/link_state']) == report.topic_counts['/zv/link_state']
    assert (killed / 'killed_0.mcap').read_bytes() == before  # original untouched
    assert not (killed / 'metadata.yaml').exists()
    assert 'recovered' in report.summary()


def test_recover_drops_a_half_written_chunk(tmp_path, records) -> None:
    killed = killed_bag(tmp_path, records, flushed_chunks=2, unflushed=0)
    mcap_file = killed / 'killed_0.mcap'
    data = mcap_file.read_bytes()
    first_chunk_end = len(data) // 2  # roughly inside the second chunk
    mcap_file.write_bytes(data[:first_chunk_end + len(data) // 4])
    report = recover_bag(killed)
    assert report.message_count == len(records) // 2
    assert report.dropped_bytes > 0
    assert raw_records(report.output) == records[:len(records) // 2]


def test_recover_in_place(tmp_path, records) -> None:
    killed = killed_bag(tmp_path, records, flushed_chunks=1, unflushed=5)
    report = recover_bag(killed, in_place=True)
    assert report.output == killed
    assert sorted(p.name for p in killed.iterdir()) == ['killed_0.mcap', 'metadata.yaml']
    assert len(raw_records(killed)) == len(records) - 5
    assert not list(tmp_path.glob('.killed*'))


def test_recover_bad_input(tmp_path, records, written_bag) -> None:
    with pytest.raises(BagError, match='no such bag'):
        recover_bag(tmp_path / 'nothing')
    (tmp_path / 'empty').mkdir()
    (tmp_path / 'empty' / 'empty.mcap').write_bytes(b'')
    with pytest.raises(BagError, match='is empty'):
        recover_bag(tmp_path / 'empty')
    (tmp_path / 'junk').mkdir()
    (tmp_path / 'junk' / 'junk.mcap').write_bytes(b'not an mcap file at all')
    with pytest.raises(BagError, match='not an MCAP file'):
        recover_bag(tmp_path / 'junk')
    with pytest.raises(BagError, match='already a complete bag'):
        recover_bag(written_bag)
    killed = killed_bag(tmp_path, records, flushed_chunks=1, unflushed=0)
    taken = tmp_path / 'taken'
    taken.mkdir()
    with pytest.raises(BagError, match='exists already'):
        recover_bag(killed, taken)
    assert not list(taken.iterdir())


# ---------------------------------------------------------------- what rosbag2 writes

def test_mcap_file_is_named_as_rosbag2_names_it(tmp_path) -> None:
    writer = BagWriter(tmp_path / 'fork1')
    assert writer.close() == tmp_path / 'fork1'
    assert sorted(p.name for p in (tmp_path / 'fork1').iterdir()) == ['fork1_0.mcap',
                                                                     'metadata.yaml']


def test_infinite_qos_durations_are_jazzys(written_bag) -> None:
    info = yaml.safe_load((written_bag / 'metadata.yaml').read_text())
    topic = info['rosbag2_bagfile_information']['topics_with_message_count'][0]
    qos = topic['topic_metadata']['offered_qos_profiles'][0]
    for key in ('deadline', 'lifespan', 'liveliness_lease_duration'):
        # RMW_DURATION_INFINITE of Jazzy's rmw: INT64_MAX ns.
        assert qos[key] == {'sec': 9223372036, 'nsec': 854775807}, key
        assert qos[key]['sec'] * 10**9 + qos[key]['nsec'] == 2**63 - 1


def test_schemas_embed_the_msg_files_with_comments(written_bag) -> None:
    from mcap.reader import make_reader

    share = Path(bag_types.package_msg_files('flexlink_msgs')[0]).parent
    link_msg = (share / 'LinkState.msg').read_text()
    with (written_bag / 'copy_0.mcap').open('rb') as f:
        schemas = {s.name: s.data.decode() for s in make_reader(f).get_summary().schemas.values()}
    text = schemas[LINK]
    assert text.startswith(link_msg)  # the file as installed, comments and units included
    assert 'float64 tip_deflection          # lateral tip deflection' in text
    assert '\n' + '=' * 80 + '\nMSG: std_msgs/Header\n# Standard metadata' in text
    assert '\nMSG: builtin_interfaces/Time\n' in text
    assert text.count('MSG: ') == 2  # each dependency once
    accel = schemas[ACCEL]
    assert '\nMSG: geometry_msgs/Accel\n' in accel and '\nMSG: geometry_msgs/Vector3\n' in accel
    # The hash is that of the type, not of the text: comments do not change it.
    assert bag_types.type_info_from_msgdef(LINK, text).rihs01 == \
        bag_types.type_info(LINK).rihs01


def test_custom_data_goes_into_metadata_and_survives_a_repair(tmp_path, records) -> None:
    writer, channels = start_writer(tmp_path / 'lossy', records)
    write_all(writer, channels, records)
    writer.custom_data['messages_lost'] = '7'
    writer.close()
    info = yaml.safe_load((tmp_path / 'lossy' / 'metadata.yaml').read_text())
    assert info['rosbag2_bagfile_information']['custom_data'] == {'messages_lost': '7'}
    (tmp_path / 'lossy' / 'metadata.yaml').write_text('rosbag2_bagfile_information: [')
    report = recover_bag(tmp_path / 'lossy')
    info = yaml.safe_load((report.output / 'metadata.yaml').read_text())
    assert info['rosbag2_bagfile_information']['custom_data'] == {'messages_lost': '7'}


# ---------------------------------------------------------------- one check, one verdict

@pytest.mark.parametrize('damage', ['unparsable', 'not_a_mapping', 'wrong_file', 'no_topics'])
def test_corrupt_metadata_is_named_alike_and_repaired(tmp_path, written_bag, records,
                                                      damage) -> None:
    bag = tmp_path / 'copy'
    shutil.copytree(written_bag, bag)
    metadata = bag / 'metadata.yaml'
    text = metadata.read_text()
    metadata.write_text({
        'unparsable': text[: len(text) // 2] + ': [',
        'not_a_mapping': '- just a list\n',
        'wrong_file': text.replace('copy_0.mcap', 'other_0.mcap'),
        'no_topics': text.replace('topics_with_message_count', 'topics_renamed'),
    }[damage])
    with pytest.raises(BagError, match=r'corrupt metadata\.yaml .*run scripts/flexlink '
                                       r'bag-recover') as err:
        read_bag(bag)
    problem = _one_line(err).split(': ', 1)[1].split('; run ')[0]
    report = recover_bag(bag)
    assert report.problem == problem  # bag-recover names what the reader named
    assert report.stopped_at == ''  # the MCAP file was intact: read to its footer
    assert raw_records(report.output) == records  # nothing lost
    assert read_bag(report.output)['/zv/link_state'].stamp_s.size == N
    with pytest.raises(BagError, match='already a complete bag'):
        recover_bag(report.output)


def test_damage_the_summary_hides_is_found_by_both(tmp_path, written_bag, records) -> None:
    """A chunk broken in the middle of an otherwise complete file (footer intact)."""
    from mcap.reader import make_reader

    bag = tmp_path / 'copy'
    shutil.copytree(written_bag, bag)
    mcap_file = bag / 'copy_0.mcap'
    with mcap_file.open('rb') as f:
        chunk = make_reader(f).get_summary().chunk_indexes[0]
    data = bytearray(mcap_file.read_bytes())
    middle = chunk.chunk_start_offset + chunk.chunk_length // 2
    data[middle:middle + 16] = bytes(16)  # inside the zstd data: the chunk's CRC fails
    mcap_file.write_bytes(bytes(data))
    with pytest.raises(BagError, match=r'damaged record.*run scripts/flexlink bag-recover'):
        read_bag(bag)
    report = recover_bag(bag)
    assert 'damaged record' in report.problem
    assert report.stopped_at
