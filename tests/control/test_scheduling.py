"""Scheduling: SCHED_FIFO and CPU affinity reach every thread, bad requests are named.

Each check runs in a child interpreter so that this test process keeps its own scheduling.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys

import pytest

_REPORT = """
import json, os, threading, time
from mrfob_control.ros.scheduling import set_process_scheduling
stop = threading.Event()
early = threading.Thread(target=stop.wait)  # exists before the call
early.start()
done = set_process_scheduling({priority}, {cpus})
late = threading.Thread(target=stop.wait)  # created after: inherits from its creator
late.start()
time.sleep(0.05)
tids = [int(t) for t in os.listdir('/proc/self/task')]
out = {{'done': done, 'threads': [(os.sched_getscheduler(t), os.sched_getparam(t).sched_priority,
                                 sorted(os.sched_getaffinity(t))) for t in tids]}}
stop.set()
print(json.dumps(out))
"""


def _child(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=60)


def _fifo_allowed() -> bool:
    probe = _child('import os; os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))')
    return probe.returncode == 0


def test_priority_and_affinity_apply_to_every_thread():
    if not _fifo_allowed():
        pytest.fail('this machine refuses SCHED_FIFO to this user: the test needs root or '
                    "CAP_SYS_NICE (the brief's machine grants it)")
    cpu = min(os.sched_getaffinity(0))
    result = _child(_REPORT.format(priority=3, cpus=[cpu]))
    assert result.returncode == 0, result.stderr
    out = json.loads(result.stdout)
    assert out['done'].startswith(f'SCHED_FIFO priority 3, CPUs [{cpu}] on ')
    assert len(out['threads']) == 3  # main, early, late
    assert all(t == [os.SCHED_FIFO, 3, [cpu]] for t in out['threads']), out['threads']


def test_nothing_requested_changes_nothing():
    result = _child(_REPORT.format(priority=0, cpus=None))
    out = json.loads(result.stdout)
    assert out['done'] == 'unchanged'
    assert all(t[0] == os.SCHED_OTHER for t in out['threads'])


@pytest.mark.parametrize(('priority', 'cpus', 'words'), [
    (100, None, 'sched_priority = 100 is outside 0..99'),
    (-1, None, 'sched_priority = -1'),
    (0, [4096], 'cpu_affinity = [4096] is not a non-empty subset'),
    (0, [], 'cpu_affinity = [] is not a non-empty subset'),
])
def test_invalid_requests_are_refused_with_the_name(priority, cpus, words):
    from mrfob_control.ros.scheduling import set_process_scheduling

    with pytest.raises(ValueError, match=re.escape(words)):
        set_process_scheduling(priority, cpus)


def test_refusal_by_the_os_says_what_to_grant():
    if os.geteuid() != 0:
        pytest.fail('needs root to drop to an unprivileged user for the check')
    # Imported as root, then dropped to nobody (setuid clears the capabilities; rtprio 0).
    code = ('import os\n'
            'from mrfob_control.ros.scheduling import set_process_scheduling, SchedulingError\n'
            'os.setgid(65534); os.setuid(65534)\n'
            'try:\n    set_process_scheduling(10, None)\n'
            'except SchedulingError as exc:\n    print(exc)\n')
    result = _child(code)
    assert result.returncode == 0, result.stderr
    assert 'not permitted to set SCHED_FIFO' in result.stdout
    assert 'CAP_SYS_NICE' in result.stdout


@pytest.mark.parametrize(('text', 'cpus'), [('1', [1]), ('0,2-3', [0, 2, 3]), (' 0 , 1 ', [0, 1])])
def test_cpu_lists_parse_as_taskset_takes_them(text, cpus):
    from mrfob_control.ros.scheduling import parse_cpu_list

    assert parse_cpu_list(text) == cpus


@pytest.mark.parametrize('text', ['one', '3-1', '-1', '0,,1', '1.5'])
def test_bad_cpu_lists_are_refused_with_the_name(text):
    from mrfob_control.ros.scheduling import parse_cpu_list

    with pytest.raises(ValueError, match="cpu_affinity = .* is not a CPU list such as '1'"):
        parse_cpu_list(text)
