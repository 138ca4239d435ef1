"""Read rosbag2 bags without a ROS install, including bags whose recorder was killed.

Two paths, chosen by :func:`open_bag`:

- a closed bag (``metadata.yaml`` present): ``rosbags.highlevel.AnyReader``, with the message
  definitions stored in the bag (no type registration);
- recovery (no ``metadata.yaml``, or ``recover=True``, or a lone ``.mcap`` file): every
  ``.mcap`` file of the directory is read sequentially with the ``mcap`` library's
  :class:`~mcap.stream_reader.StreamReader` (no summary or index needed) up to the last
  complete record, i.e. the last chunk the recorder closed; the unfinished chunk at the end is
  what is lost (see :mod:`mrfob_tools.bag.writer`). sqlite3 files are read with ``sqlite3``
  (the rows committed before the kill).

Errors are :class:`~mrfob_tools.bag.errors.BagReadError` with a one-line message.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
import sqlite3
import struct

import numpy as np
from rosbags.typesys import get_types_from_msg, get_typestore, Stores
from rosbags.typesys.store import Typestore

from .errors import BagReadError

__all__ = ['Bag', 'RawTopic', 'TopicInfo', 'open_bag', 'read_raw']

_MCAP_MAGIC = b'\x89MCAP0\r\n'


@dataclass(frozen=True)
class TopicInfo:
    """A topic of a bag: name, type ('pkg/msg/Name'), message count, stored definition."""

    name: str
    msgtype: str
    count: int
    msgdef: str = ''


@dataclass
class RawTopic:
    """Serialized messages of one topic in bag order; log times [ns] as int64."""

    name: str
    msgtype: str
    log_time: np.ndarray
    data: list


@dataclass
class Bag:
    """An opened bag: its topics, a typestore built from its stored definitions, and notes.

    ``recovered`` is true when it was read without its index (a recorder killed, or
    ``recover=True``); ``notes`` says what was done (one line each).
    """

    path: Path
    topics: dict[str, TopicInfo]
    typestore: Typestore
    recovered: bool = False
    notes: list[str] = field(default_factory=list)
    _files: tuple[Path, ...] = ()
    _storage: str = 'mcap'

    @property
    def message_count(self) -> int:
        """Total number of messages (of the recovered part, when recovered)."""
        return sum(t.count for t in self.topics.values())

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[tuple[str, int, bytes]]:
        """Yield (topic, log time [ns], serialized CDR bytes) in bag order."""
        wanted = set(self.topics if topics is None else topics)
        if not self.recovered:
            yield from _anyreader_messages(self.path, wanted)
        elif self._storage == 'sqlite3':
            for path in self._files:
                yield from _sqlite_messages(path, wanted)
        else:
            for path in self._files:
                for topic, t, data, _ in _mcap_records(path, wanted):
                    yield topic, t, data

    def deserialize(self, data: bytes, msgtype: str):
        """Deserialize one CDR message with the bag's own definitions (rosbags objects)."""
        return self.typestore.deserialize_cdr(data, msgtype)


def _typestore_from(defs: dict[str, str]) -> Typestore:
    types = {}
    for msgtype, text in defs.items():
        if text:
            types.update(get_types_from_msg(text, msgtype))
    store = get_typestore(Stores.EMPTY)
    store.register(types)
    return store


# ------------------------------------------------------------------------------------------
# closed bags: rosbags AnyReader
# ------------------------------------------------------------------------------------------
def _open_closed(path: Path) -> Bag:
    from rosbags.highlevel import AnyReader, AnyReaderError
    from rosbags.rosbag2 import ReaderError

    try:
        with AnyReader([path]) as reader:
            topics = {}
            for c in reader.connections:
                prev = topics.get(c.topic)
                count = c.msgcount + (prev.count if prev else 0)
                topics[c.topic] = TopicInfo(c.topic, c.msgtype, count, c.msgdef.data)
            store = reader.typestore
    except (AnyReaderError, ReaderError, OSError, ValueError, KeyError) as exc:
        text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        msg = (f'cannot read bag {path}: {text} (truncated or damaged? '
               'analyze --recover reads what is complete)')
        raise BagReadError(msg) from None
    return Bag(path, topics, store)


def _anyreader_messages(path: Path, wanted: set[str]) -> Iterator[tuple[str, int, bytes]]:
    from rosbags.highlevel import AnyReader

    with AnyReader([path]) as reader:
        conns = [c for c in reader.connections if c.topic in wanted]
        if not conns:
            return
        for conn, t, data in reader.messages(connections=conns):
            yield conn.topic, t, data


# ------------------------------------------------------------------------------------------
# recovery: sequential MCAP / sqlite3 reading
# ------------------------------------------------------------------------------------------
def _mcap_records(path: Path, wanted: set[str] | None,
                  defs: dict | None = None) -> Iterator[tuple[str, int, bytes, str]]:
    """Yield (topic, log time, data, msgtype) of complete records; stop at the first cut."""
    from mcap.exceptions import McapError
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    schemas, channels = {}, {}
    with path.open('rb') as f:
        try:
            for rec in StreamReader(f, record_size_limit=2**31).records:
                if isinstance(rec, Message):
                    ch = channels.get(rec.channel_id)
                    if ch is not None and (wanted is None or ch[0] in wanted):
                        yield ch[0], rec.log_time, rec.data, ch[1]
                elif isinstance(rec, Schema):
                    schemas[rec.id] = rec
                    if defs is not None:
                        defs[rec.name] = rec.data.decode()
                elif isinstance(rec, Channel):
                    schema = schemas.get(rec.schema_id)
                    channels[rec.id] = (rec.topic, schema.name if schema else '')
        except (McapError, EOFError, ValueError, OSError, struct.error, IndexError):
            return  # truncated: everything complete before the cut has been yielded


def _scan_mcap(path: Path, totals: dict[str, list], defs: dict[str, str]) -> None:
    for topic, _, _, msgtype in _mcap_records(path, None, defs):
        entry = totals.setdefault(topic, [msgtype, 0])
        entry[1] += 1


def _sqlite_messages(path: Path, wanted: set[str]) -> Iterator[tuple[str, int, bytes]]:
    conn = sqlite3.connect(f'file:{path}?mode=ro', uri=True)
    try:
        names = dict(conn.execute('SELECT id, name FROM topics'))
        for topic_id, t, data in conn.execute(
                'SELECT topic_id, timestamp, data FROM messages ORDER BY timestamp, id'):
            if names.get(topic_id) in wanted:
                yield names[topic_id], t, data
    finally:
        conn.close()


def _open_recovered(path: Path, files: list[Path], storage: str, why: str) -> Bag:
    totals: dict[str, list] = {}
    defs: dict[str, str] = {}
    for f in files:
        if f.stat().st_size == 0:
            msg = f'storage file {f} is empty (0 bytes)'
            raise BagReadError(msg)
        if storage == 'mcap':
            with f.open('rb') as fh:
                if fh.read(8) != _MCAP_MAGIC:
                    msg = f'{f} is not an MCAP file (bad magic)'
                    raise BagReadError(msg)
            _scan_mcap(f, totals, defs)
        else:
            try:
                conn = sqlite3.connect(f'file:{f}?mode=ro', uri=True)
                try:
                    for name, msgtype, count in conn.execute(
                            'SELECT t.name, t.type, COUNT(m.id) FROM topics t '
                            'LEFT JOIN messages m ON m.topic_id = t.id GROUP BY t.id'):
                        entry = totals.setdefault(name, [msgtype, 0])
                        entry[1] += count
                    for msgtype, text in conn.execute(
                            'SELECT topic_type, encoded_message_definition '
                            'FROM message_definitions'):
                        defs[msgtype] = text
                finally:
                    conn.close()
            except sqlite3.DatabaseError as exc:
                msg = f'cannot read sqlite3 file {f}: {exc}'
                raise BagReadError(msg) from None
    topics = {name: TopicInfo(name, msgtype, count, defs.get(msgtype, ''))
              for name, (msgtype, count) in totals.items()}
    n = sum(t.count for t in topics.values())
    if n == 0:
        msg = f'no complete message in {path} ({why}; the recorder wrote no complete chunk)'
        raise BagReadError(msg)
    note = (f'recovered {n} messages from {len(files)} {storage} file(s) of {path} ({why}); '
            'messages of the unfinished last chunk are lost')
    return Bag(path, topics, _typestore_from(defs), recovered=True, notes=[note],
               _files=tuple(files), _storage=storage)


# ------------------------------------------------------------------------------------------
def open_bag(path: Path | str, *, recover: bool = False) -> Bag:
    """Open a bag directory (or a lone .mcap file) for reading.

    Parameters
    ----------
    path : rosbag2 directory (``metadata.yaml`` + storage files) or an ``.mcap`` file.
    recover : read the storage files sequentially even if ``metadata.yaml`` is present (for a
        truncated bag). Without ``metadata.yaml`` recovery is automatic and noted.

    Raises
    ------
    BagReadError : missing path, empty file, not a bag, unreadable or truncated storage.
    """
    path = Path(path)
    if not path.exists():
        msg = f'no such bag: {path}'
        raise BagReadError(msg)
    if path.is_file():
        if path.stat().st_size == 0:
            msg = f'{path} is empty (0 bytes)'
            raise BagReadError(msg)
        with path.open('rb') as f:
            magic = f.read(8)
        if magic != _MCAP_MAGIC:
            msg = f'{path} is not a bag (expected a rosbag2 directory or an .mcap file)'
            raise BagReadError(msg)
        return _open_recovered(path, [path], 'mcap', 'single MCAP file read sequentially')
    mcaps = sorted(path.glob('*.mcap'), key=_split_index)
    db3s = sorted(path.glob('*.db3'), key=_split_index)
    files, storage = (mcaps, 'mcap') if mcaps or not db3s else (db3s, 'sqlite3')
    meta = path / 'metadata.yaml'
    if meta.is_file() and not recover:
        if meta.stat().st_size == 0:
            msg = f'{meta} is empty (0 bytes)'
            raise BagReadError(msg)
        for f in files:
            if f.stat().st_size == 0:
                msg = f'storage file {f} is empty (0 bytes)'
                raise BagReadError(msg)
        return _open_closed(path)
    if not files:
        what = 'metadata.yaml' if not meta.is_file() else 'storage files'
        msg = f'{path} is not a bag (no {what}, no .mcap or .db3 files)'
        raise BagReadError(msg)
    why = 'recover requested' if meta.is_file() else 'no metadata.yaml: recorder did not close'
    return _open_recovered(path, files, storage, why)


def _split_index(p: Path) -> tuple[int, str]:
    stem = p.stem.rsplit('_', 1)
    return (int(stem[1]), p.name) if len(stem) == 2 and stem[1].isdigit() else (-1, p.name)


def read_raw(bag: Bag, topics: Iterable[str] | None = None,
             progress: Callable[[int, int], None] | None = None,
             every: int = 100_000) -> dict[str, RawTopic]:
    """Collect the serialized messages of ``topics`` (default all) per topic, in bag order.

    ``progress(done, total)`` is called every ``every`` messages and at the end, for bags of
    at least ``every`` messages.
    """
    wanted = list(bag.topics if topics is None else [t for t in topics if t in bag.topics])
    total = sum(bag.topics[t].count for t in wanted)
    times: dict[str, list] = {t: [] for t in wanted}
    datas: dict[str, list] = {t: [] for t in wanted}
    done = 0
    for topic, t, data in bag.messages(wanted):
        times[topic].append(t)
        datas[topic].append(data)
        done += 1
        if progress is not None and total >= every and done % every == 0:
            progress(done, total)
    if progress is not None and total >= every:
        progress(done, total)
    return {t: RawTopic(t, bag.topics[t].msgtype, np.asarray(times[t], dtype=np.int64),
                        datas[t]) for t in wanted}
