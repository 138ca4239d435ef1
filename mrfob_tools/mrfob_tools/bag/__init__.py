"""Bag tools without ROS: write serialized messages, read and recover bags, decode in bulk.

Public API: :class:`BagWriter` (recording core), :func:`open_bag` / :func:`read_raw` (reading,
with recovery of a bag whose recorder was killed), :func:`decode_messages` (numpy bulk
decoding of fixed-layout CDR messages), :func:`summarize` / :func:`format_summary` (what
``ros2 bag info`` prints), :func:`mrfob_typestore`, and the errors. The player
(:mod:`mrfob_tools.bag.player`, ``ros2 bag play``) needs rclpy and is imported on its own.
"""

from __future__ import annotations

from .decode import decode_messages, is_fixed_layout, stamp_ns
from .errors import (
    BagError,
    BagExistsError,
    BagReadError,
    BagWriteError,
    DecodeError,
    NoDataError,
)
from .info import BagSummary, format_summary, summarize, TopicSummary
from .reader import Bag, open_bag, RawTopic, read_raw, TopicInfo
from .synthetic import encode_messages, parameter_event, write_run_bag
from .typestore import interface_msg_dir, mrfob_typestore
from .writer import BagWriter, CHUNK_AGE, CHUNK_SIZE, FileInfo, STORAGES

__all__ = [
    'CHUNK_AGE',
    'CHUNK_SIZE',
    'STORAGES',
    'Bag',
    'BagError',
    'BagExistsError',
    'BagReadError',
    'BagSummary',
    'BagWriteError',
    'BagWriter',
    'DecodeError',
    'FileInfo',
    'NoDataError',
    'RawTopic',
    'TopicInfo',
    'TopicSummary',
    'decode_messages',
    'encode_messages',
    'format_summary',
    'interface_msg_dir',
    'is_fixed_layout',
    'mrfob_typestore',
    'open_bag',
    'parameter_event',
    'read_raw',
    'stamp_ns',
    'summarize',
    'write_run_bag',
]
