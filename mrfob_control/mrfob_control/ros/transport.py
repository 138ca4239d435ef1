"""The DDS transport the nodes use unless the user chose one: UDP, no shared memory.

Fast DDS's default pairs shared memory with UDP. After a peer dies (SIGKILL, a crash), a send
to it over shared memory can block for the port health check (about 1 s by default): the send
of the very state that says the torque was cut (docs/reliability.md, "Killed nodes"). So every
node starts with ``FASTDDS_BUILTIN_TRANSPORTS=UDPv4`` (Fast DDS's own switch, read when the
participant is created) unless the user configured Fast DDS (that variable, an XML profiles
file) or another middleware. Under ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` rmw_fastrtps
8.4 maps its shared-memory segments whatever the variable or an XML profile says (checked
with /proc/<pid>/maps): :func:`choose_transport` returns what is then in force, and
docs/reliability.md says what it costs. Nothing is printed, since a node's start-up output
stays its ready line.
"""

from __future__ import annotations

from collections.abc import MutableMapping
import os

__all__ = ['DEFAULT_TRANSPORT', 'USER_SETTINGS', 'choose_transport']

DEFAULT_TRANSPORT = 'UDPv4'
# Any of these means the user has configured Fast DDS: leave the transports to them.
USER_SETTINGS = ('FASTDDS_BUILTIN_TRANSPORTS', 'FASTDDS_DEFAULT_PROFILES_FILE',
                 'FASTRTPS_DEFAULT_PROFILES_FILE')


def choose_transport(environ: MutableMapping[str, str] | None = None) -> str | None:
    """Set the nodes' default transport in ``environ`` (os.environ); return what is in force.

    Returns None when another RMW than Fast DDS is selected (nothing to set).
    """
    env = os.environ if environ is None else environ
    rmw = env.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    if not rmw.startswith('rmw_fastrtps'):
        return None
    for name in USER_SETTINGS:
        if env.get(name):
            return f'{name}={env[name]} (yours)'
    env['FASTDDS_BUILTIN_TRANSPORTS'] = DEFAULT_TRANSPORT
    if env.get('ROS_AUTOMATIC_DISCOVERY_RANGE', '').upper() == 'LOCALHOST':
        return ('shared memory and UDP (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST: rmw_fastrtps '
                'adds shared memory itself)')
    return f'FASTDDS_BUILTIN_TRANSPORTS={DEFAULT_TRANSPORT} (default)'
