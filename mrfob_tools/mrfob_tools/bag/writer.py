"""Recording core without ROS: a rosbag2 bag directory written from serialized (CDR) messages.

:class:`BagWriter` writes what a subscription hands over, untouched (no deserialise/serialise
round trip), into a rosbag2 directory (``metadata.yaml`` + one storage file per split):
MCAP by default, sqlite3 on request. MCAP files are written with the public
:class:`mcap.writer.Writer` of the ``mcap`` package, in the records rosbag2's MCAP plugin
writes; sqlite3 files with :mod:`sqlite3` in rosbag2's table layout. ``rosbags.rosbag2.Writer``
is not used because it lacks four things this recorder needs:

- split by duration and/or size: ``<name>_0.mcap``, ``<name>_1.mcap``, ... in one directory,
  all listed in ``metadata.yaml`` (the layout ``ros2 bag record --max-bag-duration`` makes);
- a chunk size of :data:`CHUNK_SIZE` instead of a fixed 1 MiB, plus a maximum chunk age
  :data:`CHUNK_AGE`, and the file is flushed to the operating system after every chunk;
- refusal to overwrite unless ``overwrite=True``, which removes only a directory that looks like
  a bag (``metadata.yaml`` or storage files inside, nothing else);
- the sqlite3 storage is committed at every flush, so a killed recorder leaves a readable file.

Message definitions are stored in the bag (MCAP schema records / sqlite3 ``message_definitions``
table; ``msgdef`` and RIHS01 hash from the typestore), so readers need no type registration. The
MCAP file gets message indexes and a summary (chunk indexes, statistics) when closed.

What a SIGKILL loses (MCAP): messages are collected in an in-memory chunk and reach the file
when the chunk closes, i.e. when it holds :data:`CHUNK_SIZE` = 256 KiB or its first message is
older than :data:`CHUNK_AGE` = 0.5 s (checked at every write and at every :meth:`flush`). A
SIGKILL therefore loses the unfinished chunk: at most 256 KiB and at most about 0.5 s of
messages (plus the time between two flush calls when no message arrives). With the full mrfob
topic set at 2 kHz (about 10,000 messages/s of ~130 bytes each, ~1.3 MB/s) a chunk closes every
~0.2 s, so about 0.2 s (~2,000 messages) are lost. The size was chosen as that trade-off:
smaller chunks lose less but add a chunk record, a chunk index and one message-index record
per topic each time (~200 bytes); 256 KiB keeps that overhead below 0.1 %. Everything up to the
last closed chunk is recovered by :func:`mrfob_tools.bag.reader.open_bag`. ``metadata.yaml``
and the MCAP summary are written only by :meth:`BagWriter.close` (SIGINT/SIGTERM in the
recorder). For sqlite3 a SIGKILL loses the messages since the last commit (flush).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from importlib.metadata import version as package_version
from pathlib import Path
import shutil
import sqlite3
import time
from typing import TYPE_CHECKING

from mcap.writer import CompressionType, Writer as McapStreamWriter
from rosbags.interfaces import (
    Connection,
    ConnectionExtRosbag2,
    MessageDefinition,
    MessageDefinitionFormat,
    Qos,
)
import yaml

from .errors import BagExistsError, BagWriteError
from .typestore import mrfob_typestore

if TYPE_CHECKING:  # the class of what rosbags' public get_typestore returns
    from rosbags.typesys.store import Typestore

__all__ = ['CHUNK_AGE', 'CHUNK_SIZE', 'STORAGES', 'BagWriter', 'FileInfo']

CHUNK_SIZE = 256 * 1024  # MCAP chunk size [bytes] (see the module docstring for the choice)
CHUNK_AGE = 0.5  # maximum age of an open MCAP chunk [s]
STORAGES = ('mcap', 'sqlite3')
_BAG_VERSION = 9  # rosbag2 metadata version of Jazzy
_BAG_SUFFIXES = ('.mcap', '.db3', '.db3-journal', '.db3-wal', '.db3-shm')
_MESSAGE_RECORD = 31  # bytes of an MCAP message record besides its data (opcode, length, ...)
_LIBRARY = f'mrfob_tools BagWriter (mcap {package_version("mcap")})'


class _McapFile:
    """One MCAP storage file of a bag, written by the ``mcap`` package's :class:`Writer`.

    The records are those of rosbag2's MCAP storage plugin: profile ``ros2``, a ``ros2msg``
    schema per message type, a ``cdr`` channel per topic whose metadata holds the offered QoS
    profiles (YAML text) and the RIHS01 type hash, a ``rosbag2`` metadata record with the
    file's metadata at the end. The writer's own size-based chunking is switched off: chunks
    close here, on size or age, and every closed chunk goes to the operating system at once.
    """

    def __init__(self, path: Path, chunk_size: int, chunk_age: float) -> None:
        self.path = path
        self.stream = path.open('xb')
        self.writer = McapStreamWriter(self.stream, chunk_size=2**62,
                                       compression=CompressionType.NONE)
        self.writer.start(profile='ros2', library=_LIBRARY)
        self.schemas: dict[str, int] = {}
        self.channels: dict[int, int] = {}  # connection id -> channel id
        self.chunk_size = chunk_size
        self.chunk_age = chunk_age
        self.chunk_bytes = 0  # message records in the open chunk [bytes]
        self.chunk_messages = 0  # messages in the open chunk (what a SIGKILL now loses)
        self.chunk_opened = None  # monotonic time of the first message of the open chunk [s]

    def add_msgtype(self, connection: Connection) -> None:
        """Store the message definition of ``connection``'s type (one schema per type)."""
        self.schemas[connection.msgtype] = self.writer.register_schema(
            connection.msgtype, 'ros2msg', connection.msgdef.data.encode())

    def add_connection(self, connection: Connection, offered_qos_profiles: str) -> None:
        """Add the channel of ``connection`` (its type's schema must be stored already)."""
        self.channels[connection.id] = self.writer.register_channel(
            connection.topic, 'cdr', self.schemas[connection.msgtype],
            {'offered_qos_profiles': offered_qos_profiles,
             'topic_type_hash': connection.digest})

    def write(self, connection: Connection, timestamp: int, data: bytes | memoryview) -> None:
        """Append one message to the open chunk; close the chunk when full or old."""
        self.writer.add_message(self.channels[connection.id], timestamp, data, timestamp)
        self.chunk_bytes += _MESSAGE_RECORD + len(data)
        self.chunk_messages += 1
        now = time.monotonic()
        if self.chunk_opened is None:
            self.chunk_opened = now
        if self.chunk_bytes >= self.chunk_size or now - self.chunk_opened >= self.chunk_age:
            self.close_chunk()

    def close_chunk(self) -> None:
        """Write the open chunk and its message indexes and hand the bytes to the OS."""
        self.writer.flush()
        self.chunk_bytes = self.chunk_messages = 0
        self.chunk_opened = None

    def flush(self) -> None:
        """Close the open chunk if it holds messages older than the chunk age."""
        if self.chunk_opened is not None and time.monotonic() - self.chunk_opened >= \
                self.chunk_age:
            self.close_chunk()

    def pending_bytes(self) -> int:
        """Return the size of the file plus the open chunk [bytes]."""
        return self.stream.tell() + self.chunk_bytes

    def close(self, version: int, metadata: str) -> None:
        """Write the last chunk, the ``rosbag2`` metadata record and the summary; close."""
        del version  # the MCAP plugin keeps it in the metadata text only
        self.writer.flush()  # the last chunk first: the metadata record follows it
        self.writer.add_metadata('rosbag2', {'serialized_metadata': metadata})
        self.writer.finish()
        self.stream.close()


# rosbag2's sqlite3 storage layout (schema version 4, the one Jazzy writes and reads).
_SQLITE_SCHEMA = """
CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT NOT NULL);
CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER NOT NULL,
                      metadata TEXT NOT NULL);
CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,
                    serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL,
                    type_description_hash TEXT NOT NULL);
CREATE TABLE message_definitions(id INTEGER PRIMARY KEY, topic_type TEXT NOT NULL,
                                 encoding TEXT NOT NULL,
                                 encoded_message_definition TEXT NOT NULL,
                                 type_description_hash TEXT NOT NULL);
CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL,
                      timestamp INTEGER NOT NULL, data BLOB NOT NULL);
CREATE INDEX timestamp_idx ON messages (timestamp ASC);
INSERT INTO schema(schema_version, ros_distro) VALUES (4, 'jazzy');
"""


class _Sqlite3File:
    """One sqlite3 storage file of a bag (rosbag2's layout), committed at every flush.

    Written with :mod:`sqlite3` directly: rosbags' own sqlite3 writer is not public API, and
    the layout is rosbag2's five tables above.
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self.conn = sqlite3.connect(f'file:{path}', uri=True)
        self.conn.executescript(_SQLITE_SCHEMA)
        self.bytes = 0

    def add_msgtype(self, connection: Connection) -> None:
        """Store the message definition of ``connection``'s type."""
        self.conn.execute(
            'INSERT INTO message_definitions (topic_type, encoding, encoded_message_definition,'
            ' type_description_hash) VALUES (?, ?, ?, ?)',
            (connection.msgtype, 'ros2msg', connection.msgdef.data, connection.digest))

    def add_connection(self, connection: Connection, offered_qos_profiles: str) -> None:
        """Add the topic of ``connection``."""
        self.conn.execute('INSERT INTO topics VALUES (?, ?, ?, ?, ?, ?)', (
            connection.id, connection.topic, connection.msgtype, 'cdr', offered_qos_profiles,
            connection.digest))

    def write(self, connection: Connection, timestamp: int, data: bytes | memoryview) -> None:
        """Insert one message row."""
        self.conn.execute('INSERT INTO messages (topic_id, timestamp, data) VALUES (?, ?, ?)',
                          (connection.id, timestamp, data))
        self.bytes += len(data) + 24

    def flush(self) -> None:
        """Commit the messages written so far."""
        self.conn.commit()

    def pending_bytes(self) -> int:
        """Return the approximate size of the database [bytes]."""
        return self.bytes

    def close(self, version: int, metadata: str) -> None:
        """Store the file's metadata, commit and close."""
        self.conn.execute('INSERT INTO metadata (metadata_version, metadata) VALUES (?, ?)',
                          (version, metadata))
        self.conn.commit()
        self.conn.close()


@dataclass
class FileInfo:
    """One storage file of a bag: name, first and last timestamp [ns], message count."""

    path: Path
    start: int = 2**63 - 1
    end: int = 0
    count: int = 0


def _looks_like_bag(path: Path) -> bool:
    entries = list(path.iterdir())
    return bool(entries) and all(
        e.is_file() and (e.name == 'metadata.yaml' or e.name.endswith(_BAG_SUFFIXES))
        for e in entries)


class BagWriter:
    """Write serialized messages into a rosbag2 bag directory (see the module docstring).

    Parameters
    ----------
    path : bag directory to create; it must not exist unless ``overwrite``.
    storage : 'mcap' (default) or 'sqlite3'.
    overwrite : remove an existing bag directory at ``path`` first (only if it holds nothing
        but a bag's files; any other directory or file is refused).
    split_duration : start a new storage file when the current one spans this much message
        time [s]; None: no split by duration.
    split_size : start a new storage file when the current one reaches this size [bytes];
        None: no split by size.
    chunk_size : MCAP chunk size [bytes]. chunk_age : maximum age of an open MCAP chunk [s].
    typestore : where message definitions come from; default: ROS 2 Jazzy + mrfob_interfaces.
    """

    def __init__(self, path: Path | str, *, storage: str = 'mcap', overwrite: bool = False,
                 split_duration: float | None = None, split_size: int | None = None,
                 chunk_size: int = CHUNK_SIZE, chunk_age: float = CHUNK_AGE,
                 typestore: Typestore | None = None) -> None:
        self.path = Path(path)
        if storage not in STORAGES:
            msg = f'storage = {storage!r} must be one of {STORAGES}'
            raise BagWriteError(msg)
        for name, value in (('split_duration', split_duration), ('split_size', split_size),
                            ('chunk_size', chunk_size), ('chunk_age', chunk_age)):
            if value is not None and not value > 0:
                msg = f'{name} = {value!r} must be > 0'
                raise BagWriteError(msg)
        self.storage_id = storage
        self.overwrite = overwrite
        self.split_duration_ns = None if split_duration is None else int(split_duration * 1e9)
        self.split_size = split_size
        self.chunk_size = int(chunk_size)
        self.chunk_age = float(chunk_age)
        self.typestore = typestore
        self.connections: list[Connection] = []
        self._qos: dict[int, str] = {}
        self._qos_list: dict[int, list] = {}
        self.counts: dict[int, int] = {}
        self.files: list[FileInfo] = []
        self._storage = None
        self._closed = False

    # ---------------------------------------------------------------------------------------
    def open(self) -> BagWriter:
        """Create the bag directory and the first storage file; refuse to overwrite."""
        if self.path.exists() or self.path.is_symlink():
            if not self.overwrite:
                msg = f'{self.path} exists already; not overwriting (overwrite=True replaces it)'
                raise BagExistsError(msg, self.path)
            # A symlink is refused too: rmtree cannot remove one (an OSError with a traceback
            # in `record --overwrite`), and following it would delete somewhere else.
            if self.path.is_symlink() or not self.path.is_dir() \
                    or not _looks_like_bag(self.path):
                msg = f'{self.path} exists and is not a bag directory; not removing it'
                raise BagWriteError(msg)
            shutil.rmtree(self.path)
        try:
            self.path.mkdir(mode=0o755, parents=True)
        except OSError as exc:
            msg = f'cannot create bag directory {self.path}: {exc.strerror}'
            raise BagWriteError(msg) from None
        self._start_file()
        return self

    def _start_file(self) -> None:
        suffix = '.mcap' if self.storage_id == 'mcap' else '.db3'
        info = FileInfo(self.path / f'{self.path.name}_{len(self.files)}{suffix}')
        if self.storage_id == 'mcap':
            self._storage = _McapFile(info.path, self.chunk_size, self.chunk_age)
        else:
            self._storage = _Sqlite3File(info.path)
        self.files.append(info)
        added = set()
        for conn in self.connections:
            if conn.msgtype not in added:
                self._storage.add_msgtype(conn)
                added.add(conn.msgtype)
            self._storage.add_connection(conn, self._qos[conn.id])

    def _require_open(self) -> None:
        if self._storage is None:
            msg = f'bag {self.path} is not open'
            raise BagWriteError(msg)

    def add_connection(self, topic: str, msgtype: str, *, msgdef: str | None = None,
                       rihs01: str | None = None,
                       offered_qos_profiles: Sequence[Qos] = ()) -> Connection:
        """Register ``topic`` of ``msgtype`` ('pkg/msg/Name'); return the connection to write to.

        ``msgdef`` (ros2msg text with dependencies) and ``rihs01`` default to the typestore's.
        """
        self._require_open()
        if any(c.topic == topic for c in self.connections):
            msg = f'topic {topic} was added already'
            raise BagWriteError(msg)
        if msgdef is None or rihs01 is None:
            store = self.typestore or mrfob_typestore()
            if msgtype not in store.fielddefs:
                msg = f'no message definition for {msgtype} (topic {topic})'
                raise BagWriteError(msg)
            msgdef = msgdef or store.generate_msgdef(msgtype, ros_version=2)[0]
            rihs01 = rihs01 or store.hash_rihs01(msgtype)
        conn = Connection(
            id=len(self.connections) + 1, topic=topic, msgtype=msgtype,
            msgdef=MessageDefinition(MessageDefinitionFormat.MSG, msgdef), digest=rihs01,
            msgcount=0,
            ext=ConnectionExtRosbag2(serialization_format='cdr',
                                     offered_qos_profiles=list(offered_qos_profiles)),
            owner=self)
        # metadata.yaml (v9) holds the profiles as a list; the storage files as YAML text.
        self._qos_list[conn.id] = _qos_dicts(offered_qos_profiles)
        self._qos[conn.id] = _yaml_dump(self._qos_list[conn.id]).strip()
        if all(c.msgtype != msgtype for c in self.connections):
            self._storage.add_msgtype(conn)
        self._storage.add_connection(conn, self._qos[conn.id])
        self.connections.append(conn)
        self.counts[conn.id] = 0
        return conn

    def write(self, connection: Connection, timestamp: int, data: bytes | memoryview) -> None:
        """Write one serialized message received at ``timestamp`` [ns] on ``connection``."""
        self._require_open()
        info = self.files[-1]
        if info.count and (
                (self.split_duration_ns is not None
                 and timestamp - info.start >= self.split_duration_ns)
                or (self.split_size is not None
                    and self._storage.pending_bytes() >= self.split_size)):
            self._finish_file()
            self._start_file()
            info = self.files[-1]
        self._storage.write(connection, timestamp, data)
        self.counts[connection.id] += 1
        info.count += 1
        if timestamp < info.start:
            info.start = timestamp
        if timestamp > info.end:
            info.end = timestamp

    def flush(self) -> None:
        """Hand old buffered messages to the file (MCAP: close an old chunk; sqlite3: commit)."""
        if self._storage is not None:
            self._storage.flush()

    def _finish_file(self) -> None:
        info = self.files[-1]
        self._storage.close(_BAG_VERSION, _yaml_dump(self._file_metadata([info])).strip())
        self._storage = None

    @property
    def message_count(self) -> int:
        """Number of messages written so far."""
        return sum(self.counts.values())

    def _file_metadata(self, files: Sequence[FileInfo]) -> dict:
        written = [f for f in files if f.count]
        start = min((f.start for f in written), default=0)
        end = max((f.end for f in written), default=0)
        ids = {c.id for c in self.connections}
        counts = self.counts if len(files) == len(self.files) else dict.fromkeys(ids, 0)
        return {
            'version': _BAG_VERSION,
            'storage_identifier': self.storage_id,
            'relative_file_paths': [f.path.name for f in files],
            'duration': {'nanoseconds': max(0, end - start)},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': sum(f.count for f in files),
            'topics_with_message_count': [
                {'topic_metadata': {
                    'name': c.topic, 'type': c.msgtype, 'serialization_format': 'cdr',
                    'offered_qos_profiles': self._qos_list[c.id],
                    'type_description_hash': c.digest},
                 'message_count': counts[c.id]}
                for c in self.connections],
            'compression_format': '',
            'compression_mode': '',
            'files': [
                {'path': f.path.name,
                 'starting_time': {'nanoseconds_since_epoch': f.start if f.count else 0},
                 'duration': {'nanoseconds': max(0, f.end - f.start) if f.count else 0},
                 'message_count': f.count}
                for f in files],
            'custom_data': None,
            'ros_distro': 'jazzy',
        }

    def close(self) -> None:
        """Close the last storage file (MCAP summary, indexes) and write ``metadata.yaml``."""
        if self._closed:
            return
        self._require_open()
        self._finish_file()
        text = _yaml_dump({'rosbag2_bagfile_information': self._file_metadata(self.files)})
        tmp = self.path / 'metadata.yaml.tmp'
        tmp.write_text(text, 'utf8')
        tmp.replace(self.path / 'metadata.yaml')
        self._closed = True

    def __enter__(self) -> BagWriter:
        """Open the bag."""
        return self.open()

    def __exit__(self, *exc) -> None:
        """Close the bag (also on an exception: what was written stays readable)."""
        if self._storage is not None:
            self.close()


def _yaml_dump(data) -> str:
    return yaml.safe_dump(data, default_flow_style=False, sort_keys=False)


def _duration(d) -> dict[str, int]:
    return {'sec': d.sec, 'nsec': d.nsec}


def _qos_dicts(profiles: Sequence[Qos]) -> list[dict]:
    """Offered QoS profiles as rosbag2 metadata v9 writes them (a list of dicts).

    Written here because rosbags keeps its own conversion out of its public API.
    """
    return [{'history': q.history.name.lower(), 'depth': q.depth,
             'reliability': q.reliability.name.lower(),
             'durability': q.durability.name.lower(),
             'deadline': _duration(q.deadline), 'lifespan': _duration(q.lifespan),
             'liveliness': q.liveliness.name.lower(),
             'liveliness_lease_duration': _duration(q.liveliness_lease_duration),
             'avoid_ros_namespace_conventions': q.avoid_ros_namespace_conventions}
            for q in profiles]
