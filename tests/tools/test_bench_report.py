"""benchmarks/report.py on a hand-made run: the header's fields and the tables' numbers.

The generator of docs/benchmarks.md only reads JSON; these tests feed it a small set written
here and read the figures back out of the markdown, so that a renamed key or a wrong column
fails here, not on the lead's hour-long ``make bench``.
"""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path
import time

import pytest

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location('bench_report', ROOT / 'benchmarks' / 'report.py')
report = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(report)


# The run's times as run_all.py writes them (time.gmtime): the epoch and 1 h 2 min 3 s later.
START, END = (time.strftime('%Y-%m-%d %H:%M:%S UTC', time.gmtime(t)) for t in (0, 3723))


def _entry(command: str, seconds: float = 12.0, returncode: int = 0, tail=()) -> dict:
    return {'command': command, 'started_utc': START, 'seconds': seconds,
            'returncode': returncode, 'load_before': [1.5, 1.25, 1.0],
            'load_after': [1.75, 1.25, 1.0], 'tail': list(tail)}


RUN = {
    'command': 'make bench', 'quick': False, 'note': '', 'commit': 'abc1234', 'dirty': True,
    'started_utc': START, 'finished_utc': END,
    'machine': {'cpu_model': 'Test CPU @ 2.00GHz', 'cores': 2, 'usable_cores': 2,
                'memory_gib': 23.5, 'system': 'Linux 6.1'},
    'versions': {'python': '3.11.2', 'rclpy': '7.1.5'},
    'ros_env': {'ROS_DOMAIN_ID': '45'},
    'load_before': [0.52, 0.61, 0.73], 'load_after': [2.04, 1.87, 1.11],
    'benchmarks': {
        'realtime': _entry('scripts/in_env python benchmarks/bench_realtime.py --json x.json'),
        'failsafe_idle': _entry('scripts/in_env python benchmarks/bench_failsafe.py --only idle'),
        'nodes': _entry('scripts/in_env python benchmarks/bench_nodes.py --json n.json'),
        'arm': _entry('scripts/in_env python benchmarks/bench_arm.py', returncode=1,
                      tail=['Traceback (most recent call last):', 'RuntimeError: no arm']),
    },
}
GOOD = {'preset': 'validation', 'processes': 'one', 'load': 'idle', 'ticks': 0.987,
        'states': 0.9912, 'scaled': 0.004, 'plant_wall': 1.0012, 'start_missed': -0.0004,
        'truth': 1.0, 'cores': 0.83, 'floor_cores': 0.41, 'over_floor': 2.0243902439,
        'rss_mb': 212.4, 'latency_ms': 0.151, 'rtt_ms': 0.122, 'over_rtt': 1.2377, 'cuts': 0}
BAD = {**GOOD, 'preset': 'six_joints', 'ticks': 0.912, 'cores': 1.27, 'scaled': math.nan,
       'rss_mb': 298.0}
REALTIME = {'load_average': [1.0, 1.0, 1.0], 'rows': [GOOD, BAD]}
FAILSAFE = {'transport': 'nodes', 'actuator_params': [], 'rows': [
    {'load': 'idle', 'node': 'controller', 'kills': 4, 'flagged': 4, 'misses': 0,
     'delays': [14.0, 15.5, 16.25, 61.0], 'min': 14.0, 'median': 15.875, 'p90': 47.575,
     'p99': 59.6575, 'worst': 61.0, 'states/s': 1995.3, 'latency p50 [ms]': 0.16,
     'latency p99 [ms]': 0.41}]}
NODES = {'scenario': 'fig7', 'controller': 3, 'seconds': 4.0, 'repeats': 3, 'floor_goal': 0.9,
         'setups': {'rclpy floor': [], 'composed': []},
         'rclpy floor': {'rtf_median': 1.25, 'rtf_min': 1.2, 'rtf_max': 1.3, 'of_floor': 1.0,
                         'us_per_period_median': 400.0, 'errors': []},
         'composed': {'rtf_median': 1.0, 'rtf_min': 0.95, 'rtf_max': 1.1, 'of_floor': 0.8,
                      'us_per_period_median': 500.0, 'errors': []}}


def _write(tmp_path: Path, run: dict = RUN) -> str:
    (tmp_path / 'run.json').write_text(json.dumps(run))
    (tmp_path / 'realtime.json').write_text(json.dumps(REALTIME))  # NaN as JSON's NaN
    (tmp_path / 'failsafe_idle.json').write_text(json.dumps(FAILSAFE))
    (tmp_path / 'nodes.json').write_text(json.dumps(NODES))
    return report.write(tmp_path, tmp_path / 'docs' / 'benchmarks.md')


def _table(text: str, heading: str, first_header: str) -> list[dict[str, str]]:
    """Return the rows of the first table under ``## heading`` starting with ``first_header``."""
    section = text.split(f'## {heading}\n', 1)[1].split('\n## ', 1)[0]
    lines = [ln for ln in section.splitlines() if ln.startswith('|')]
    start = next(i for i, ln in enumerate(lines) if ln.split('|')[1].strip() == first_header)
    headers = [c.strip() for c in lines[start].strip('|').split('|')]
    rows = []
    for ln in lines[start + 2:]:
        cells = [c.strip() for c in ln.strip('|').split('|')]
        if len(cells) != len(headers):
            break
        rows.append(dict(zip(headers, cells, strict=True)))
    return rows


def _number(cell: str) -> float:
    return float(cell.replace(',', '').removesuffix('%').strip())


def test_header_names_commit_time_machine_load_and_versions(tmp_path):
    """The header holds every field of run.json: commit and dirty, times, CPU, cores, loads."""
    text = _write(tmp_path)
    assert (tmp_path / 'docs' / 'benchmarks.md').read_text() == text
    head = text.split('\n## ', 1)[0]
    assert head.startswith('# Benchmarks\n')
    assert 'Generated by `make bench`' in head and 'quick mode' not in head
    rows = [ln.strip('|').split('|') for ln in head.splitlines() if ln.startswith('| ')]
    fields = {k.strip(): v.strip() for k, v in rows}
    assert fields['commit'] == 'abc1234 (dirty: uncommitted changes)'
    assert fields['run (UTC)'] == f'{START} to {END}'
    assert fields['CPU'] == 'Test CPU @ 2.00GHz'
    assert fields['cores'].startswith('2 ')
    assert fields['load average (1, 5, 15 min)'] == \
        '0.52, 0.61, 0.73 before, 2.04, 1.87, 1.11 after'
    assert fields['versions'] == 'python 3.11.2, rclpy 7.1.5'
    assert fields['ROS environment'] == 'ROS_DOMAIN_ID=45'


def test_realtime_table_equals_the_json_and_checks_issue_25_targets(tmp_path):
    """Every figure of each row reads back as the JSON's to its printed precision."""
    rows = _table(_write(tmp_path), 'Real time at 2 kHz (issue 25)', 'preset')
    assert [r['preset'] for r in rows] == ['validation', 'six_joints']
    for row, want in zip(rows, (GOOD, BAD), strict=True):
        assert _number(row['ticks']) == pytest.approx(100 * want['ticks'], abs=0.05)
        assert _number(row['states']) == pytest.approx(100 * want['states'], abs=0.05)
        assert _number(row['cores']) == pytest.approx(want['cores'], abs=0.005)
        assert _number(row['plant/wall']) == pytest.approx(want['plant_wall'], abs=5e-5)
        assert _number(row['RSS [MB]']) == pytest.approx(want['rss_mb'], abs=0.5)
        assert _number(row['over RTT']) == pytest.approx(want['over_rtt'], abs=0.05)
        assert _number(row['false cuts']) == want['cuts']
    assert rows[0]['issue-25 targets'] == 'met'
    assert rows[0]['start missed [s]'] == '0.00'  # not -0.00
    assert rows[1]['scaled'] == '-'  # NaN in the JSON
    missed = rows[1]['issue-25 targets']
    assert missed.startswith('missed: ')
    assert {m.strip() for m in missed.removeprefix('missed: ').split(',')} == \
        {'cores <= 1.0', 'ticks >= 95 %', 'scaled <= 1 % (not measured)'}


def test_failsafe_and_nodes_tables_equal_the_json(tmp_path):
    """Kill delays and lockstep ratios read back equal; a 61 ms worst misses the 50 ms target."""
    text = _write(tmp_path)
    (row,) = _table(text, 'Fail-safe: controller killed, idle (issue 28)', 'load')
    want = FAILSAFE['rows'][0]
    for column, key in (('min [ms]', 'min'), ('median [ms]', 'median'), ('p90 [ms]', 'p90'),
                        ('p99 [ms]', 'p99'), ('worst [ms]', 'worst')):
        assert _number(row[column]) == pytest.approx(want[key], abs=0.05), column
    assert (row['kills'], row['flagged'], row['not flagged']) == ('4', '4', '0')
    assert row['issue-28 target'] == 'worst <= 50 ms: missed'
    rows = _table(text, 'Lockstep nodes against the rclpy floor', 'set-up')
    assert [r['set-up'] for r in rows] == ['rclpy floor', 'composed']
    assert _number(rows[1]['of floor']) == pytest.approx(0.8)
    assert rows[1]['RTF median [min, max]'] == '1.00 [0.95, 1.10]'
    assert _number(rows[0]['us/period']) == pytest.approx(400.0)


def test_failed_benchmark_shows_its_output_and_the_rest_still_render(tmp_path):
    """A benchmark that exited 1 without JSON gets its output's end; sections keep the order."""
    text = _write(tmp_path)
    arm = text.split('## Arm plant integrators\n', 1)[1]
    assert '**Failed** (exit status 1)' in arm and 'RuntimeError: no arm' in arm
    order = [ln.removeprefix('## ') for ln in text.splitlines() if ln.startswith('## ')]
    assert order == ['Headline figures', *(report.SECTIONS[n][0] for n in RUN['benchmarks'])]
    assert 'Not run: core, bag, failsafe_hogs, soak, cli.' in text
    assert 'Rerun: `scripts/in_env python benchmarks/bench_realtime.py --json x.json` ' \
        '(took 12 s' in text


def test_quick_mode_is_marked_not_results(tmp_path):
    """A quick run's page says so in its title and a bold line under it."""
    text = _write(tmp_path, {**RUN, 'quick': True, 'command': 'make bench QUICK=1'})
    first, *_ = text.splitlines()
    assert first == '# Benchmarks — quick mode (not results)'
    assert 'These figures are not results.' in text.split('\n## ', 1)[0]


def test_headline_figures_quote_the_tables(tmp_path):
    """The headline bullets carry the same numbers as the realtime, fail-safe and nodes rows."""
    head = _write(tmp_path).split('## Headline figures\n', 1)[1].split('\n## ', 1)[0]
    bullets = [ln for ln in head.splitlines() if ln.startswith('- ')]
    assert len(bullets) == 3  # real time (composed only in this set), kills, lockstep
    assert 'validation 98.7 % / 0.83 idle; six_joints 91.2 % / 1.27 idle' in bullets[0]
    assert 'idle, each, 4 kills: worst 61.0 ms, p99 59.7 ms, 0 not flagged' in bullets[1]
    assert 'real-time factor 1.00, 0.80 of' in bullets[2]
