"""BagWriter and open_bag: round trips, readers without type registration, splits, recovery."""

from __future__ import annotations

import os
from pathlib import Path
import subprocess
import sys
import textwrap

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from mrfob_tools.bag import (
    BagExistsError,
    BagReadError,
    BagWriteError,
    BagWriter,
    encode_messages,
    mrfob_typestore,
    open_bag,
    read_raw,
)
import numpy as np
import pytest
from rosbags.highlevel import AnyReader

CS = 'mrfob_interfaces/msg/ControllerState'


def _messages(n: int, start: int = 0) -> list[bytes]:
    k = np.arange(start, start + n)
    return encode_messages(CS, n, {'header.stamp.sec': k // 2000,
                                   'header.stamp.nanosec': (k % 2000) * 500_000,
                                   'tau_ref': 0.001 * k, 'tick': k, 'mode': 'mrfob'})


def _write(path: Path, n: int, **options) -> list[bytes]:
    datas = _messages(n)
    with BagWriter(path, **options) as w:
        conn = w.add_connection('/controller_state', CS)
        for i, d in enumerate(datas):
            w.write(conn, 10**9 + i * 500_000, d)
    return datas


def test_closed_mcap_bag_opens_with_anyreader_and_mcap_without_registration(tmp_path):
    """Both readers return every message unchanged; the MCAP has a summary and message indexes."""
    bag = tmp_path / 'run'
    datas = _write(bag, 3000, chunk_size=64 * 1024)
    with AnyReader([bag]) as reader:  # no default typestore: definitions come from the bag
        got = [bytes(raw) for _, _, raw in reader.messages()]
        msgs = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()]
    assert got == datas
    assert [int(x.tick) for x in msgs] == list(range(3000))
    files = sorted(bag.glob('*.mcap'))
    assert [f.name for f in files] == ['run_0.mcap']
    with files[0].open('rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary.statistics.message_count == 3000
        assert len(summary.chunk_indexes) > 3  # 64 KiB chunks of ~150-byte messages
        assert all(ci.message_index_offsets for ci in summary.chunk_indexes)
        assert summary.schemas[1].name == CS and b'MSG: std_msgs/Header' in \
            summary.schemas[1].data
        ticks = [m.tick for _, _, _, m in reader.iter_decoded_messages()]
    assert ticks == list(range(3000))


def test_sqlite3_storage_round_trip(tmp_path):
    """A sqlite3 bag holds the same bytes, read back by AnyReader."""
    bag = tmp_path / 'db'
    datas = _write(bag, 500, storage='sqlite3')
    assert (bag / 'db_0.db3').is_file()
    with AnyReader([bag]) as reader:
        assert [bytes(raw) for _, _, raw in reader.messages()] == datas


def test_overwrite_is_refused_unless_asked_and_never_for_other_directories(tmp_path):
    """An existing bag raises; overwrite replaces it; a non-bag directory is never removed."""
    bag = tmp_path / 'run'
    _write(bag, 10)
    with pytest.raises(BagExistsError, match='exists already') as refused:
        BagWriter(bag).open()
    assert isinstance(refused.value, BagWriteError) and refused.value.path == bag
    _write(bag, 20, overwrite=True)
    assert open_bag(bag).message_count == 20
    other = tmp_path / 'precious'
    other.mkdir()
    (other / 'notes.txt').write_text('keep me')
    with pytest.raises(BagWriteError, match='not a bag directory'):
        BagWriter(other, overwrite=True).open()
    assert (other / 'notes.txt').read_text() == 'keep me'


def test_split_by_duration_and_size_keeps_every_message_in_order(tmp_path):
    """2 s of messages split every 0.5 s give 4 files; a size split gives several; all read."""
    bag = tmp_path / 'dur'
    datas = _write(bag, 4000, split_duration=0.5)
    assert [f.name for f in sorted(bag.glob('*.mcap'))] == [f'dur_{i}.mcap' for i in range(4)]
    with AnyReader([bag]) as reader:
        assert [bytes(raw) for _, _, raw in reader.messages()] == datas
    bag2 = tmp_path / 'size'
    datas = _write(bag2, 4000, split_size=200_000, chunk_size=50_000)
    files = sorted(bag2.glob('*.mcap'))
    assert len(files) >= 2
    assert all(f.stat().st_size < 200_000 + 60_000 for f in files)
    with AnyReader([bag2]) as reader:
        assert [bytes(raw) for _, _, raw in reader.messages()] == datas


_KILLED_WRITER = textwrap.dedent("""
    import os, signal, sys
    from mrfob_tools.bag import BagWriter, encode_messages
    import numpy as np
    n = int(sys.argv[2])
    k = np.arange(n)
    datas = encode_messages('mrfob_interfaces/msg/ControllerState', n,
                            {'tick': k, 'header.stamp.sec': k, 'mode': 'mrfob'})
    w = BagWriter(sys.argv[1], chunk_size=32 * 1024, chunk_age=1e6).open()
    c = w.add_connection('/controller_state', 'mrfob_interfaces/msg/ControllerState')
    for i, d in enumerate(datas):
        w.write(c, 1000 + i, d)
    pending = w._storage.chunk_messages
    print(n - pending, flush=True)
    os.kill(os.getpid(), signal.SIGKILL)
""")


def test_killed_writer_leaves_every_message_of_the_closed_chunks(tmp_path):
    """After SIGKILL there is no metadata.yaml and recovery returns all closed-chunk messages."""
    bag = tmp_path / 'killed'
    proc = subprocess.run([sys.executable, '-c', _KILLED_WRITER, str(bag), '5000'],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == -9, proc.stderr
    closed = int(proc.stdout.strip())
    assert 0 < closed < 5000
    assert not (bag / 'metadata.yaml').exists()
    with pytest.raises(Exception):  # noqa: B017 (any rosbags error: the index is missing)
        AnyReader([bag]).open()
    rec = open_bag(bag)
    assert rec.recovered and 'no metadata.yaml' in rec.notes[0]
    raw = read_raw(rec)['/controller_state']
    ticks = [int(rec.deserialize(d, CS).tick) for d in raw.data]
    assert ticks == list(range(closed))
    assert raw.log_time.tolist() == [1000 + i for i in range(closed)]


def test_truncated_bag_with_metadata_fails_in_one_line_and_recovers_on_request(tmp_path):
    """A cut MCAP raises BagReadError naming --recover; recover=True reads a strict prefix."""
    bag = tmp_path / 'cut'
    datas = _write(bag, 3000, chunk_size=32 * 1024)
    f = bag / 'cut_0.mcap'
    size = f.stat().st_size
    with f.open('r+b') as fh:
        fh.truncate(size // 2)
    with pytest.raises(BagReadError, match='--recover') as err:
        open_bag(bag)
    assert '\n' not in str(err.value)
    rec = open_bag(bag, recover=True)
    got = read_raw(rec)['/controller_state'].data
    assert 0 < len(got) < 3000
    assert [bytes(d) for d in got] == datas[:len(got)]


@pytest.mark.parametrize(('make', 'match'), [
    (lambda p: p, 'no such bag'),
    (lambda p: (p.write_bytes(b''), p)[1], r'empty \(0 bytes\)'),
    (lambda p: (p.write_text('hello, not a bag\n'), p)[1], 'is not a bag'),
    (lambda p: (p.mkdir(), p)[1], 'is not a bag'),
    (lambda p: (p.mkdir(), (p / 'metadata.yaml').write_text(''), p)[2], 'empty'),
    (lambda p: (p.mkdir(), (p / 'x_0.mcap').write_bytes(b''), p)[2], 'empty'),
    (lambda p: (p.mkdir(), (p / 'x_0.mcap').write_bytes(b'garbage!garbage'), p)[2],
     'not an MCAP'),
])
def test_bad_inputs_raise_one_line_errors(tmp_path, make, match):
    """Each kind of bad input raises BagReadError with a one-line message saying what is wrong."""
    path = make(tmp_path / 'input')
    with pytest.raises(BagReadError, match=match) as err:
        open_bag(path)
    assert '\n' not in str(err.value)


def test_killed_sqlite_writer_keeps_committed_rows(tmp_path):
    """A sqlite3 bag without metadata.yaml is recovered with the rows committed by flush()."""
    bag = tmp_path / 'sq'
    w = BagWriter(bag, storage='sqlite3').open()
    conn = w.add_connection('/controller_state', CS)
    datas = _messages(300)
    for i, d in enumerate(datas[:200]):
        w.write(conn, i, d)
    w.flush()
    for i, d in enumerate(datas[200:]):
        w.write(conn, 200 + i, d)
    w._storage.conn.close()  # as if killed: the last 100 rows were never committed
    rec = open_bag(bag)
    assert rec.recovered
    assert [bytes(d) for d in read_raw(rec)['/controller_state'].data] == datas[:200]


def test_typestore_reads_the_installed_definitions():
    """The mrfob typestore knows every .msg of mrfob_interfaces and ROS 2 Jazzy's types."""
    store = mrfob_typestore()
    msg_dir = Path(__file__).resolve().parents[2] / 'mrfob_interfaces' / 'msg'
    for f in msg_dir.glob('*.msg'):
        assert f'mrfob_interfaces/msg/{f.stem}' in store.fielddefs
    assert 'rcl_interfaces/msg/ParameterEvent' in store.fielddefs
    assert os.path.basename(str(msg_dir)) == 'msg'
