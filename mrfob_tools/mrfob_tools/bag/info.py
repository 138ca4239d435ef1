"""What ``ros2 bag info`` prints about a bag, without ROS: a summary and rosbag2's layout of it.

:func:`summarize` reads a bag's ``metadata.yaml`` (rosbag2 metadata version 9, as
:class:`~mrfob_tools.bag.writer.BagWriter` and rosbag2 write it): storage files, storage id,
ROS distribution, start time, duration, message counts and, per topic, type, count,
serialization format and the QoS profiles its publishers offered. The bag size is the size of
the files in the bag directory, as rosbag2 computes it (``rcutils_calculate_directory_size``).
A bag without ``metadata.yaml`` (recorder killed) or a lone ``.mcap`` file is read with
:func:`mrfob_tools.bag.reader.open_bag`'s recovery instead: counts, start and end come from
the complete messages, and the summary says so in ``notes``.

:func:`format_summary` is rosbag2 0.26 (Jazzy)'s ``format_bag_meta_data``
(rosbag2_py/src/rosbag2_py/format_bag_metadata.cpp): a leading empty line, field names padded
to 19 columns, ``Bag size`` in B/KiB/MiB/GiB/TiB with one decimal (none for B), ``Duration``
as seconds with nine decimals, ``Start`` / ``End`` as local date and time
(``%b %e %Y %H:%M:%S.<ns>``) followed by the seconds since the epoch, ``Messages`` without
service events, then ``Topic information:`` with one ``Topic: ... | Type: ... | Count: ... |
Serialization Format: ...`` line per topic (service event topics left out), ``Service:`` and
``Service information:`` for recorded service events.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
import datetime
from pathlib import Path

import yaml

from .errors import BagReadError
from .reader import open_bag

__all__ = ['BagSummary', 'TopicSummary', 'format_summary', 'is_service_event_topic',
           'summarize']

_INDENT = 19  # the longest field name ('Topic information:') plus one space


@dataclass(frozen=True)
class TopicSummary:
    """A topic of a bag: name, type, message count, serialization format, offered QoS."""

    name: str
    msgtype: str
    count: int
    serialization_format: str = 'cdr'
    offered_qos_profiles: tuple[dict, ...] = ()  # metadata v9 dicts ('reliability': ...)


@dataclass(frozen=True)
class BagSummary:
    """What ``ros2 bag info`` reports about a bag (times [ns], size [bytes])."""

    path: Path
    files: tuple[str, ...]
    size: int
    storage_id: str
    ros_distro: str
    start_ns: int
    duration_ns: int
    message_count: int
    topics: tuple[TopicSummary, ...]
    notes: tuple[str, ...] = field(default=())

    @property
    def end_ns(self) -> int:
        """Start plus duration [ns]."""
        return self.start_ns + self.duration_ns

    def topic(self, name: str) -> TopicSummary:
        """Return the summary of topic ``name`` (KeyError if the bag has none)."""
        for t in self.topics:
            if t.name == name:
                return t
        raise KeyError(name)


def is_service_event_topic(name: str, msgtype: str) -> bool:
    """Whether a topic holds recorded service events (rosbag2_cpp.is_service_event_topic)."""
    return ('/srv/' in msgtype and msgtype.endswith('_Event')
            and name.endswith('/_service_event'))


def _directory_size(path: Path) -> int:
    if path.is_file():
        return path.stat().st_size
    return sum(p.stat().st_size for p in path.iterdir() if p.is_file())


def summarize(path: Path | str) -> BagSummary:
    """Summary of the bag at ``path`` (rosbag2 directory or ``.mcap`` file).

    Raises
    ------
    BagReadError : no such path, not a bag, unreadable metadata or storage.
    """
    path = Path(path)
    meta = path / 'metadata.yaml'
    if path.is_dir() and meta.is_file():
        return _from_metadata(path, meta)
    return _from_messages(path)


def _from_metadata(path: Path, meta: Path) -> BagSummary:
    try:
        info = yaml.safe_load(meta.read_text('utf8'))['rosbag2_bagfile_information']
        topics = tuple(
            TopicSummary(
                name=t['topic_metadata']['name'], msgtype=t['topic_metadata']['type'],
                count=int(t['message_count']),
                serialization_format=t['topic_metadata'].get('serialization_format', ''),
                offered_qos_profiles=tuple(_qos_list(t['topic_metadata'])))
            for t in info.get('topics_with_message_count') or ())
        return BagSummary(
            path=path, files=tuple(info.get('relative_file_paths') or ()),
            size=_directory_size(path), storage_id=info.get('storage_identifier', ''),
            ros_distro=info.get('ros_distro') or '',
            start_ns=int(info['starting_time']['nanoseconds_since_epoch']),
            duration_ns=int(info['duration']['nanoseconds']),
            message_count=int(info['message_count']), topics=topics)
    except (yaml.YAMLError, KeyError, TypeError, ValueError, AttributeError) as exc:
        msg = f'cannot read {meta}: {type(exc).__name__}: {exc}'.splitlines()[0]
        raise BagReadError(msg) from None


def _qos_list(topic_metadata: dict) -> list[dict]:
    """Offered QoS profiles as dicts (v9: a list; v8 and older: YAML text of the list)."""
    profiles = topic_metadata.get('offered_qos_profiles') or []
    if isinstance(profiles, str):
        profiles = yaml.safe_load(profiles) or []
    return [p for p in profiles if isinstance(p, dict)]


def _from_messages(path: Path) -> BagSummary:
    bag = open_bag(path)
    start, end = None, None
    for _, t, _ in bag.messages():
        start = t if start is None or t < start else start
        end = t if end is None or t > end else end
    files = bag._files if bag._files else (path,)
    return BagSummary(
        path=path, files=tuple(f.name for f in files), size=_directory_size(path),
        storage_id=bag._storage, ros_distro='', start_ns=start or 0,
        duration_ns=(end - start) if start is not None else 0,
        message_count=bag.message_count,
        topics=tuple(TopicSummary(t.name, t.msgtype, t.count) for t in bag.topics.values()),
        notes=tuple(bag.notes))


# ------------------------------------------------------------------------------------------
# rosbag2's layout
# ------------------------------------------------------------------------------------------
def _format_duration(ns: int) -> str:
    """Seconds with nine decimals (format_duration's 'time_in_sec')."""
    seconds, fraction = divmod(ns, 1_000_000_000)
    return f'{seconds}.{fraction:09d}'


def _format_time_point(ns: int, tz: datetime.tzinfo | None) -> str:
    seconds, fraction = divmod(ns, 1_000_000_000)
    when = datetime.datetime.fromtimestamp(seconds, tz=tz or datetime.timezone.utc)
    if tz is None:
        when = when.astimezone()  # local time, as localtime_r
    date = f'{when:%b} {when.day:2d} {when:%Y}'  # %b %e %Y
    return f'{date} {when:%H:%M:%S}.{fraction:09d} ({_format_duration(ns)})'


def _format_file_size(size: int) -> str:
    units = ('B', 'KiB', 'MiB', 'GiB', 'TiB')
    value, index = float(size), 0
    while value >= 1024 and index < 4:
        value /= 1024
        index += 1
    return f'{value:.{0 if index == 0 else 1}f} {units[index]}'


def _indented_lines(lines: Sequence[str]) -> str:
    if not lines:
        return '\n'
    return lines[0] + '\n' + ''.join(' ' * _INDENT + line + '\n' for line in lines[1:])


def format_summary(summary: BagSummary, *, tz: datetime.tzinfo | None = None) -> str:
    """``ros2 bag info`` text of ``summary`` (times in local time, or in ``tz`` if given)."""
    services = [t for t in summary.topics if is_service_event_topic(t.name, t.msgtype)]
    topics = [t for t in summary.topics if not is_service_event_topic(t.name, t.msgtype)]
    service_events = sum(t.count for t in services)
    topic_lines = [f'Topic: {t.name} | Type: {t.msgtype} | Count: {t.count} | '
                   f'Serialization Format: {t.serialization_format}' for t in topics]
    service_lines = [
        f'Service: {t.name.removesuffix("/_service_event")} | '
        f'Type: {t.msgtype.removesuffix("_Event")} | Event Count: {t.count} | '
        f'Serialization Format: {t.serialization_format}' for t in services]
    text = (
        '\n'
        f'Files:             {_indented_lines(list(summary.files))}'
        f'Bag size:          {_format_file_size(summary.size)}\n'
        f'Storage id:        {summary.storage_id}\n'
        f'ROS Distro:        {summary.ros_distro or "unknown"}\n'
        f'Duration:          {_format_duration(summary.duration_ns)}s\n'
        f'Start:             {_format_time_point(summary.start_ns, tz)}\n'
        f'End:               {_format_time_point(summary.end_ns, tz)}\n'
        f'Messages:          {summary.message_count - service_events}\n'
        f'Topic information: {_indented_lines(topic_lines)}'
        f'Service:           {len(services)}\n'
        'Service information: ')
    if service_lines:
        text += service_lines[0] + '\n' + ''.join(
            ' ' * (_INDENT + 2) + line + '\n' for line in service_lines[1:])
    return text
