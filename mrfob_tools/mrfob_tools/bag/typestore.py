"""A rosbags typestore for ROS 2 Jazzy plus the mrfob_interfaces messages from their .msg files.

The .msg files are found through the ament index (the installed package's ``share/``), else in
the source tree next to this package (``<repo>/mrfob_interfaces/msg``), so that writing works
both from an installed workspace and from a checkout. Reading never needs this module: bags
store their message definitions.
"""

from __future__ import annotations

import functools
from pathlib import Path

from rosbags.typesys import get_types_from_msg, get_typestore, Stores
from rosbags.typesys.store import Typestore

from .errors import BagError

__all__ = ['INTERFACES_PACKAGE', 'interface_msg_dir', 'mrfob_typestore']

INTERFACES_PACKAGE = 'mrfob_interfaces'


def interface_msg_dir(package: str = INTERFACES_PACKAGE) -> Path:
    """Return the directory holding ``package``'s .msg files (ament index, else source tree)."""
    candidates = []
    try:
        from ament_index_python.packages import get_package_share_directory

        candidates.append(Path(get_package_share_directory(package)) / 'msg')
    except (ImportError, LookupError, ValueError):  # not installed / not on the index
        pass
    candidates.append(Path(__file__).resolve().parents[3] / package / 'msg')
    for path in candidates:
        if path.is_dir() and any(path.glob('*.msg')):
            return path
    msg = f'no .msg files of {package} found (looked in: {", ".join(map(str, candidates))})'
    raise BagError(msg)


@functools.lru_cache(maxsize=4)
def mrfob_typestore(package: str = INTERFACES_PACKAGE) -> Typestore:
    """Return a ROS2_JAZZY typestore with every message of ``package`` registered (cached)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for path in sorted(interface_msg_dir(package).glob('*.msg')):
        types.update(get_types_from_msg(path.read_text(), f'{package}/msg/{path.stem}'))
    store.register(types)
    return store
