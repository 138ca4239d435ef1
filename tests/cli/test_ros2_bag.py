"""``ros2 bag info`` on bags written in the test.

Expected texts are rosbag2 0.26 (Jazzy) layouts (format_bag_metadata.cpp, ros2bag/verb/info.py)
filled with what the test wrote; times are printed in UTC (``TZ=UTC``).
"""

from __future__ import annotations

from pathlib import Path
import sys

import numpy as np
import pytest

from .helpers import run_ros2

bag_tools = pytest.importorskip('mrfob_tools.bag', reason='needs the built workspace')

N = 150  # controller ticks of the synthetic run, at 100 Hz from t0 = 1 s
EVENTS = [(0.2, '/controller', {'J_r': 0.2}), (1.0, '/controller', {'f_r': 0.5})]
CS, ES = '/controller_state', '/environment_state'


def _write_run(path: Path, storage: str = 'mcap') -> Path:
    t = np.arange(N) / 100.0
    return bag_tools.write_run_bag(
        path, t, {'tick': np.arange(N), 'tau_ref': 0.01 * np.arange(N), 'mode': 'mrfob'},
        environment={'tau_e': np.linspace(0.0, 1.0, N)}, parameter_events=EVENTS,
        storage=storage)


@pytest.fixture
def utc_env(cli_env):
    """Return the ``ros2`` environment with local time = UTC."""
    return {**cli_env, 'TZ': 'UTC'}


def _size(path: Path) -> str:
    size = sum(p.stat().st_size for p in path.iterdir())
    return f'{size} B' if size < 1024 else f'{size / 1024:.1f} KiB'


def _counts(path: Path) -> dict[str, int]:
    return {name: topic.count for name, topic in bag_tools.open_bag(path).topics.items()}


# --------------------------------------------------------------------------- info


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_info_prints_rosbag2_layout_with_the_written_counts(tmp_path, ros2_exe, utc_env,
                                                             storage):
    """150 + 150 + 2 messages written from t = 1 s to 2.49 s: rosbag2's summary, line by line."""
    bag = _write_run(tmp_path / 'run', storage)
    result = run_ros2(ros2_exe, utc_env, 'bag', 'info', str(bag))
    assert (result.returncode, result.stderr) == (0, '')
    suffix = 'mcap' if storage == 'mcap' else 'db3'
    assert result.stdout == (
        '\n'
        f'Files:             run_0.{suffix}\n'
        f'Bag size:          {_size(bag)}\n'
        f'Storage id:        {storage}\n'
        'ROS Distro:        jazzy\n'
        'Duration:          1.490000000s\n'
        'Start:             Jan  1 1970 00:00:01.000000000 (1.000000000)\n'
        'End:               Jan  1 1970 00:00:02.490000000 (2.490000000)\n'
        f'Messages:          {2 * N + 2}\n'
        'Topic information: Topic: /controller_state | Type: '
        f'mrfob_interfaces/msg/ControllerState | Count: {N} | Serialization Format: cdr\n'
        '                   Topic: /environment_state | Type: '
        f'mrfob_interfaces/msg/EnvironmentState | Count: {N} | Serialization Format: cdr\n'
        '                   Topic: /parameter_events | Type: '
        'rcl_interfaces/msg/ParameterEvent | Count: 2 | Serialization Format: cdr\n'
        'Service:           0\n'
        'Service information: \n')
    result = run_ros2(ros2_exe, utc_env, 'bag', 'info', str(bag), '-t')
    assert result.stdout == f'{CS}\n{ES}\n/parameter_events\n'


def test_info_of_a_bag_whose_recorder_was_killed(tmp_path, ros2_exe, utc_env):
    """Without metadata.yaml the counts come from the complete messages (rosbag2 refuses)."""
    bag = _write_run(tmp_path / 'killed')
    (bag / 'metadata.yaml').unlink()
    result = run_ros2(ros2_exe, utc_env, 'bag', 'info', str(bag))
    assert result.returncode == 0
    assert f'Topic: {CS} | Type: mrfob_interfaces/msg/ControllerState | Count: {N} |' \
        in result.stdout
    assert 'Duration:          1.490000000s\n' in result.stdout
    assert 'ROS Distro:        unknown\n' in result.stdout


def test_info_errors(tmp_path, ros2_exe, utc_env):
    """A missing path is a usage error (status 2); a directory that is no bag fails with 1."""
    result = run_ros2(ros2_exe, utc_env, 'bag', 'info', str(tmp_path / 'nothing'))
    assert result.returncode == 2
    assert result.stderr.endswith(
        f"ros2 bag info: error: argument bag_path: Bag path '{tmp_path / 'nothing'}' "
        'does not exist!\n')
    (tmp_path / 'empty').mkdir()
    result = run_ros2(ros2_exe, utc_env, 'bag', 'info', str(tmp_path / 'empty'))
    assert (result.returncode, result.stdout) == (1, '')
    assert result.stderr.startswith('[ERROR] [ros2bag]: ')
    assert 'is not a bag' in result.stderr and result.stderr.count('\n') == 1


def test_bag_verbs_say_when_mrfob_tools_is_missing(tmp_path, monkeypatch):
    """The stand-in imports mrfob_tools only in the bag verbs, failing with one clear line."""
    from ros2_pip.cli import main

    bag = _write_run(tmp_path / 'run')
    for name in [m for m in sys.modules if m == 'mrfob_tools' or m.startswith('mrfob_tools.')]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, 'mrfob_tools', None)  # import fails as if not installed
    rc = main(['bag', 'info', str(bag)])
    assert isinstance(rc, str)
    assert rc.startswith('ros2 bag needs the mrfob_tools package of the mrfob workspace')
    assert '\n' not in rc
