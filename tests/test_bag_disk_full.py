"""A full disk while recording: one clear line, and a bag bag-recover completes losslessly.

The disk is real: a small tmpfs mounted for the test (root only; elsewhere the tests skip,
saying so), nearly filled by a filler file that the test deletes afterwards to make room for
the recovery, as a user would.
"""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from flexlink_tools import bag_types
from flexlink_tools.bag_reader import link_state_arrays, read_bag
from flexlink_tools.bag_recover import recover_bag, stream_counts
from flexlink_tools.bag_writer import BagWriter, qos_dict
from flexlink_tools.errors import BagError

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = ROOT / 'scripts'
DISK_BYTES = 1024 * 1024
FREE_BYTES = 96 * 1024  # what the filler leaves: a few flushed chunks of link_state
TIMEOUT_S = 60.0
LINK = 'flexlink_msgs/msg/LinkState'


@pytest.fixture
def small_disk(tmp_path):
    """A DISK_BYTES tmpfs with FREE_BYTES free; yields (mount point, filler file)."""
    if os.geteuid() != 0:
        pytest.skip('mounting a tmpfs needs root; the full-disk path is not exercised here')
    mount = tmp_path / 'disk'
    mount.mkdir()
    done = subprocess.run(['mount', '-t', 'tmpfs', '-o', f'size={DISK_BYTES}', 'tmpfs',
                           str(mount)], capture_output=True, text=True, check=False)
    if done.returncode != 0:
        pytest.skip(f'cannot mount a tmpfs here ({done.stderr.strip()}); the full-disk path '
                    'is not exercised')
    try:
        filler = mount / 'filler'
        filler.write_bytes(bytes(DISK_BYTES - FREE_BYTES))
        yield mount, filler
    finally:
        subprocess.run(['umount', '-l', str(mount)], check=False)


def link_state(store, k: int) -> bytes:
    msg = bag_types.new_message(LINK, tip_deflection=float(k), natural_frequencies=[1.0, 6.0],
                                header={'stamp': {'sec': 1, 'nanosec': k}})
    return bytes(store.serialize_cdr(msg, LINK))


def test_writer_on_a_full_disk_fails_once_and_loses_nothing_flushed(small_disk) -> None:
    mount, filler = small_disk
    store = bag_types.typestore()
    writer = BagWriter(mount / 'bag')
    channel = writer.add_topic('/d/link_state', bag_types.type_info(LINK), [qos_dict()])
    k = 0
    with pytest.raises(BagError) as err:
        while k < 10**6:
            writer.write(channel, 10**9 + k, link_state(store, k))
            k += 1
            if k % 200 == 0:
                writer.flush()
    text = str(err.value)
    assert '\n' not in text
    assert 'No space left on device' in text and str(writer.mcap_path) in text
    flushed = writer.flushed_count
    assert 0 < flushed <= k
    assert f'at least {flushed} of' in text
    assert writer.failure == text
    with pytest.raises(BagError, match='No space left'):  # dead: every later write says so
        writer.write(channel, 0, link_state(store, 0))
    assert writer.close() == mount / 'bag'  # no second error, no summary attempt
    assert not (mount / 'bag' / 'metadata.yaml').exists()

    filler.unlink()  # room again
    report = recover_bag(mount / 'bag')
    values = link_state_arrays(read_bag(report.output)['/d/link_state'])['tip_deflection_m']
    assert len(values) >= flushed  # everything flushed before the failure
    assert values.tolist() == [float(i) for i in range(len(values))]  # a prefix, no gaps


def test_recorder_on_a_full_disk_ends_with_one_line(small_disk, tmp_path, start_executable,
                                                    ros_node) -> None:
    mount, filler = small_disk
    bag = mount / 'bag'
    ns = '/diskfull'
    sim = start_executable('flexlink_sim', 'sim_node', '-r', f'__ns:={ns}',
                           '-p', 'real_time_factor:=10.0')
    log_path = tmp_path / 'record.log'
    with log_path.open('wb') as log:
        cli = subprocess.Popen([sys.executable, str(SCRIPTS / 'record.py'), '-o', str(bag),
                                '--namespace', ns, '--topics', 'link_state'],
                               stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        status = cli.wait(TIMEOUT_S)  # it ends by itself when the disk is full
    finally:
        if cli.poll() is None:
            os.killpg(cli.pid, 9)
        sim.stop()
    out = log_path.read_text(errors='replace')
    assert status == 1, out
    assert 'Traceback' not in out and 'Error occurred at' not in out, out
    last = out.strip().splitlines()[-1]
    assert 'FATAL' in last and 'No space left on device' in last, out
    assert f'bag-recover {bag}' in last
    assert sum('No space left' in line for line in out.splitlines()) == 1, out
    on_disk = int(re.search(r'at least (\d+) of', last).group(1))
    assert on_disk > 0
    assert sum(stream_counts(bag).values()) >= on_disk

    filler.unlink()
    done = subprocess.run([sys.executable, str(SCRIPTS / 'bag_recover.py'), str(bag)],
                          capture_output=True, text=True, timeout=TIMEOUT_S, check=False)
    assert done.returncode == 0, done.stderr
    recovered = read_bag(mount / 'bag-recovered')[f'{ns}/link_state']
    assert len(recovered) >= on_disk
