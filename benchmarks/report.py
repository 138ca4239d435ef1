"""Write docs/benchmarks.md from the JSON files of a benchmark run (reads JSON, measures nothing).

    scripts/in_env python benchmarks/report.py [DIR] [--out docs/benchmarks.md]

``DIR`` (default ``reports/bench``) is what ``benchmarks/run_all.py`` (``make bench``) leaves:
``run.json`` (commit, UTC time, machine, load averages, and per benchmark its command, wall
time and exit status) and one ``NAME.json`` per benchmark, written by the benchmark's own
``--json``. The page has a header from ``run.json``, then per benchmark what it measures, its
targets where an issue states one, the command that reruns it and its tables. Rerunning this
script on the same ``DIR`` writes the same page. Plain Python: no ROS, no numpy.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
import sys

ROOT = Path(__file__).resolve().parents[1]


# --------------------------------------------------------------------------- formatting


def fmt(value, spec: str = '.2f', scale: float = 1.0, unit: str = '') -> str:
    """``value * scale`` formatted by ``spec`` with ``unit``; '-' when missing or not finite."""
    if value is None or isinstance(value, str):
        return '-' if value is None else value
    if isinstance(value, float) and not math.isfinite(value):
        return '-'
    text = format(value * scale, spec)
    if text.startswith('-') and not any(c in text for c in '123456789'):
        text = text[1:]  # -0.0004 printed to two places is 0.00, not -0.00
    return text + (f' {unit}' if unit else '')


def pct(value, digits: int = 1) -> str:
    """Format a share [-] as a percentage, '-' when missing."""
    return fmt(value, f'.{digits}f', 100.0, '%')


def table(headers: list[str], rows: list[list[str]]) -> str:
    """Return a GitHub pipe table (a few lines: not worth a dependency in the lock file)."""
    lines = ['| ' + ' | '.join(headers) + ' |', '|' + '---|' * len(headers)]
    lines += ['| ' + ' | '.join(str(c).replace('|', '\\|') for c in row) + ' |' for row in rows]
    return '\n'.join(lines)


def _load(triple) -> str:
    return ', '.join(f'{x:.2f}' for x in triple) if triple else '-'


# --------------------------------------------------------------------------- sections


def core(d: dict) -> str:
    """bench_core.py: the offline runner, the batch, solve_ivp, the controller's tick."""
    out = []
    rows = []
    warm, cold, batch, ivp = (d.get(k) for k in ('warm', 'cold', 'batch', 'solve_ivp'))
    if warm:
        rows.append([f'warm {warm["seconds_simulated"]:g} s Fig. 7 run (RK4 1e-4 s, 2 kHz)',
                     f'{fmt(warm["best_ms"], ".1f")} ms (median {fmt(warm["median_ms"], ".1f")})'
                     f', {fmt(warm["real_time_factor"], ".0f")}x real time, '
                     f'{fmt(warm["ns_per_rk4_step"], ".0f")} ns per RK4 step',
                     '>= 300x real time'])
    if cold:
        rows.append(['cold first run, empty numba cache (compile + run), process wall',
                     f'{fmt(cold["empty_cache_s"])} s ({fmt(cold["empty_cache_from_import_s"])}'
                     ' s from first import)', '< 5 s'])
        rows.append(['cold process, numba cache on disk', f'{fmt(cold["cached_s"])} s '
                     f'({fmt(cold["cached_from_import_s"])} s from first import)', ''])
    if batch:
        rows.append([f'batch of {batch["sets"]} parameter sets ({batch["threads"]} threads)',
                     f'{fmt(batch["seconds"], ".1f")} s ({fmt(batch["ms_per_set"], ".1f")} ms '
                     'per set)', '1000 sets < 60 s'])
    if ivp:
        rows.append([f'solve_ivp RK45 over {ivp["seconds_simulated"]:g} s, same model',
                     f'{fmt(ivp["wall_s"], ".1f")} s, {fmt(ivp["ratio"], ".0f")}x the jitted '
                     f'RK4 per simulated second, tau_e RMSE {fmt(ivp["tau_e_rmse"], ".2e")} N m',
                     ''])
    for what, ms in d.get('guard_ms', {}).items():
        rows.append([f'passivity guard ({what}) per parameter change', f'{fmt(ms)} ms', ''])
    out.append(table(['figure', 'value', 'target'], rows))
    ticks = d.get('joint_ticks', [])
    if ticks:
        out.append(table(['joints', 'one kernel call [us]', 'as ForceController objects [us]',
                          'ratio'],
                         [[str(r['joints']), fmt(r['kernel_us'], '.1f'),
                           fmt(r['objects_us'], '.1f'), fmt(r['ratio'], '.1f')]
                          for r in ticks]))
    return '\n\n'.join(out)


def bag(d: dict) -> str:
    """bench_bag.py: bulk decoding against rosbags, recording at 2 kHz."""
    out = []
    dec = d.get('decoding')
    if dec:
        rows = [[r['topic'], str(r['messages']), fmt(r['bulk_per_s'], ',.0f'),
                 fmt(r['rosbags_per_s'], ',.0f'), fmt(r['ratio'], '.1f')] for r in dec['topics']]
        a = dec['all']
        rows.append(['**all**', str(a['messages']), fmt(a['bulk_per_s'], ',.0f'),
                     fmt(a['rosbags_per_s'], ',.0f'), fmt(a['ratio'], '.1f')])
        raw = dec['read_raw']
        out.append(f'Decoding a bag of {dec["ticks"]} controller ticks (raw read: '
                   f'{fmt(raw["per_s"], ",.0f")} messages/s). Targets: ratio >= 10, bulk >= '
                   '1,000,000 messages/s.')
        out.append(table(['topic', 'messages', 'bulk [msg/s]', 'rosbags [msg/s]', 'ratio'],
                         rows))
    rec = d.get('recording', [])
    if rec:
        out.append(table(
            ['recorder executor', 'seconds', 'rate [Hz]', 'topics', 'published', 'received',
             'written', 'dropped', 'in bag'],
            [[r['executor'], *(['-'] * 8)] if 'error' in r else
             [r['executor'], fmt(r['seconds'], '.0f'), fmt(r['rate_hz'], '.0f'),
              str(r['topics']), str(r['published']),
              f'{r["received"]} ({pct(r["received"] / r["published"], 2)})',
              str(r['written']), str(r['dropped']), str(r['in_bag'])] for r in rec]))
    return '\n\n'.join(out)


def nodes(d: dict) -> str:
    """bench_nodes.py: lockstep real-time factor of the nodes against rclpy's floor."""
    rows = []
    for name in d['setups']:
        f = d[name]
        errors = '; '.join(f.get('errors', []))
        rows.append([name, f'{fmt(f["rtf_median"])} [{fmt(f["rtf_min"])}, {fmt(f["rtf_max"])}]',
                     fmt(f['us_per_period_median'], '.0f'), fmt(f['of_floor']), errors or ''])
    head = (f'Scenario {d["scenario"]}, controller {d["controller"]}, {d["seconds"]:g} s '
            f'simulated per run, {d.get("repeats", "?")} repeat(s). Goal: composed >= '
            f'{d.get("floor_goal", 0.9):g} of the floor\'s RTF (issue 25).')
    return head + '\n\n' + table(['set-up', 'RTF median [min, max]', 'us/period', 'of floor',
                                  'errors'], rows)


# Issue 25's targets, per row of bench_realtime: (layouts, presets, loads, key, test, label).
_RT_TARGETS = (
    ('one', None, None, 'cores', lambda v: v <= 1.0, 'cores <= 1.0'),
    ('one', None, 'idle', 'ticks', lambda v: v >= 0.95, 'ticks >= 95 %'),
    ('one', None, 'hogs', 'ticks', lambda v: v >= 0.85, 'ticks >= 85 %'),
    ('one', None, 'idle', 'scaled', lambda v: v <= 0.01, 'scaled <= 1 %'),
    ('one', None, None, 'plant_wall', lambda v: abs(v - 1.0) <= 0.01, 'plant/wall within 1 %'),
    ('one', None, None, 'truth', lambda v: v >= 0.95, 'truth >= 95 %'),
    ('one', None, None, 'rss_mb', lambda v: v <= 300.0, 'RSS <= 300 MB'),
    ('one', None, None, 'over_rtt', lambda v: v <= 1.5, 'latency <= 1.5x RTT'),
    ('each', ('validation',), 'idle', 'ticks', lambda v: v >= 0.95, 'ticks >= 95 %'),
    ('each', ('validation',), 'hogs', 'ticks', lambda v: v >= 0.85, 'ticks >= 85 %'),
    ('each', ('two_joints',), 'idle', 'ticks', lambda v: v >= 0.85, 'ticks >= 85 %'),
    (None, None, None, 'start_missed', lambda v: v <= 0.1, 'start missed <= 0.1 s'),
    (None, ('validation', 'two_joints'), None, 'cuts', lambda v: v == 0, 'no false cuts'),
)


def realtime_missed(row: dict) -> list[str]:
    """Issue 25's targets that ``row`` misses or did not measure (the figure is missing)."""
    missed = []
    for layout, presets, load, key, ok, label in _RT_TARGETS:
        if ((layout and row['processes'] != layout) or (presets and row['preset'] not in presets)
                or (load and row['load'] != load)):
            continue
        v = row.get(key)
        if v is None or not math.isfinite(v):
            missed.append(f'{label} (not measured)')
        elif not ok(v):
            missed.append(label)
    return missed


def realtime(d: dict) -> str:
    """bench_realtime.py: the issue-25 table, bringup with the recorder in real time."""
    rows = []
    for r in d['rows']:
        missed = realtime_missed(r)
        rows.append([r['preset'], r['processes'], r['load'], pct(r.get('ticks')),
                     pct(r.get('states')), pct(r.get('scaled')), fmt(r.get('plant_wall'), '.4f'),
                     fmt(r.get('start_missed'), '.2f'), pct(r.get('truth'), 0),
                     fmt(r.get('cores')), fmt(r.get('floor_cores')), fmt(r.get('over_floor')),
                     fmt(r.get('rss_mb'), '.0f'), fmt(r.get('latency_ms'), '.3f'),
                     fmt(r.get('rtt_ms'), '.3f'), fmt(r.get('over_rtt'), '.1f'),
                     fmt(r.get('cuts'), '.0f'),
                     'met' if not missed else 'missed: ' + ', '.join(missed)])
        if 'error' in r:
            rows[-1][-1] += f' ({r["error"]})'
    return table(['preset', 'processes', 'load', 'ticks', 'states', 'scaled', 'plant/wall',
                  'start missed [s]', 'truth', 'cores', 'floor cores', 'over floor',
                  'RSS [MB]', 'latency p50 [ms]', 'bare RTT [ms]', 'over RTT',
                  'false cuts', 'issue-25 targets'], rows)


def failsafe(d: dict) -> str:
    """bench_failsafe.py: controller SIGKILLed, kill -> zero torque seen on the bus."""
    bound = {'idle': 50.0, 'hogs': 100.0}  # issue 28 [ms]
    rows = []
    for r in d['rows']:
        limit = bound.get(r['load']) if r['node'] == 'controller' else None
        verdict = '' if limit is None else (
            f'worst <= {limit:g} ms: ' + ('met' if r['flagged'] and not r['misses']
                                            and r['worst'] <= limit else 'missed'))
        rows.append([r['load'], r.get('layout', 'each'), r['node'], str(r['kills']),
                     str(r['flagged']),
                     str(r['misses']), fmt(r.get('min'), '.1f'), fmt(r.get('median'), '.1f'),
                     fmt(r.get('p90'), '.1f'), fmt(r.get('p99'), '.1f'),
                     fmt(r.get('worst'), '.1f'), fmt(r.get('states/s'), '.0f'),
                     fmt(r.get('latency p50 [ms]')), fmt(r.get('latency p99 [ms]')), verdict])
    return (f'Transport: {d.get("transport", "nodes")}; actuator parameters: '
            f'{", ".join(d.get("actuator_params") or []) or "preset"}.\n\n'
            + table(['load', 'layout', 'killed', 'kills', 'flagged', 'not flagged', 'min [ms]',
                     'median [ms]', 'p90 [ms]', 'p99 [ms]', 'worst [ms]', 'states/s',
                     'latency p50 [ms]', 'latency p99 [ms]', 'issue-28 target'], rows))


def cli(d: dict) -> str:
    """bench_cli.py: the ``ros2`` stand-in's response times, the four nodes up."""
    bound = {0: 1.0, 2: 2.0}  # issue 29: median [s]
    rows = [['first call (starts the daemon): param get', '-', fmt(d['first_call_s']),
             fmt(d['first_call_s']), '', '']]
    for load in d['loads']:
        limit = bound.get(load['hogs'])
        for r in load['daemon']:
            verdict = '' if limit is None else \
                f'median <= {limit:g} s: ' + ('met' if r['median'] <= limit else 'missed')
            rows.append([r['command'], str(load['hogs']), fmt(r['median']), fmt(r['max']),
                         str(r['wrong']) if r['wrong'] else '', verdict])
        for r in load.get('no_daemon', []):
            rows.append([r['command'] + ' --no-daemon', str(load['hogs']), fmt(r['median']),
                         fmt(r['max']), str(r['wrong']) if r['wrong'] else '', ''])
        for r in load['floor']:
            rows.append([f'floor: {r["command"]}', str(load['hogs']), fmt(r['median']),
                         fmt(r['max']), '', ''])
    out = [f'{d["calls"]} calls per row, wall time of the whole command as typed at a shell.',
           table(['command', 'CPU hogs', 'median [s]', 'max [s]', 'wrong answers', 'target'],
                 rows)]
    if d.get('phases'):
        out.append('Where a call without the daemon spends its time (fresh processes, '
                   'medians):\n\n' + table(['phase', 'median [s]', 'max [s]'],
                                           [[r['phase'], fmt(r['median'], '.3f'),
                                             fmt(r['max'], '.3f')] for r in d['phases']]))
    if d.get('new_node'):
        n = d['new_node']
        out.append(f'A just-created node is listed by the daemon after {fmt(n["median"])} s '
                   f'(median of {n["nodes"]}, max {fmt(n["max"])} s).')
    return '\n\n'.join(out)


def arm(d: dict) -> str:
    """bench_arm.py: the arm plant's integrator candidates, and a node tick's other parts."""
    rows = [[r['candidate'], fmt(r['us_per_tick'], '.1f'), fmt(r['us_per_tick_median'], '.1f'),
             pct(r['energy_drift'], 4), fmt(r['max_dtau_s'], '.2e')] for r in d['candidates']]
    out = [f'CPU time per 2 kHz tick (process time, least of {d["repeat"]} measurements of '
           f'{d["ticks"]} ticks; median beside it).',
           table(['candidate', 'us/tick', '(median)', 'energy drift', 'max dtau_s [N m]'], rows)]
    if d.get('node_tick_us'):
        out.append(table(['what else a node tick costs', 'us/tick'],
                         [[k, fmt(v, '.1f')] for k, v in d['node_tick_us'].items()]))
    return '\n\n'.join(out)


# Per benchmark: (title, renderer, what it measures and its target).
SECTIONS = {
    'core': ('Core speed (no ROS)', core,
             'The ROS-free kernels on the 30 s Fig. 7 scenario: a warm run, a cold first run '
             'with compilation, a batch of parameter sets, solve_ivp on the same model, the '
             'passivity guard and the controller tick for 1, 2 and 7 joints.'),
    'bag': ('Bags', bag,
            'The recorder at 2 kHz on six topics (messages lost) and bulk decoding of a bag '
            'against rosbags one message at a time (every value checked equal).'),
    'nodes': ('Lockstep nodes against the rclpy floor', nodes,
              "The four nodes in lockstep as fast as the messages go, composed in one process "
              "and as ros2 run processes, beside rclpy's own cost of the same message pattern "
              '(bare nodes that only republish).'),
    'realtime': ('Real time at 2 kHz (issue 25)', realtime,
                 '`bringup --record` in real time for each preset and layout, idle and beside '
                 'two CPU hogs: controller ticks and plant states in the bag per 2 kHz, ticks '
                 'with scaled gains, plant over wall time, the start the bag misses, ground '
                 'truth per tick, CPU and RSS of all processes against the floor nodes of the '
                 'same layout, loop latency over the bare round trip. The last column checks '
                 "issue 25's targets."),
    'failsafe_idle': ('Fail-safe: controller killed, idle (issue 28)', failsafe,
                      'The controller SIGKILLed at random phases in real time, with one '
                      'process per node (each) and with actuator, environment and reference '
                      'composed and the controller in its own process (composed): time from '
                      'the kill to the first actuator state with zero torque '
                      'and the flag. Target: every one <= 50 ms.'),
    'failsafe_hogs': ('Fail-safe: controller killed, two CPU hogs (issue 28)', failsafe,
                      'The same beside two CPU hogs. Target: every one <= 100 ms.'),
    'soak': ('Ten minutes beside two CPU hogs: false cuts (issue 28)', realtime,
             '`bringup --record` (composed) for 600 s beside two CPU hogs, no node killed: '
             '"false cuts" counts the times the actuator went to 0 N m (command timeout or '
             'environment lost) with every process alive. Target: none, controller ticking.'),
    'cli': ('ros2 command line response', cli,
            'Wall time of `ros2 node list`, `topic list`, `param get` and `param set` as typed '
            'at a shell, the four nodes up. Target (issue 29): median <= 1 s idle, <= 2 s '
            'beside two CPU hogs.'),
    'arm': ('Arm plant integrators', arm,
            "CPU per tick, energy drift over 10 s without friction and stick-slip error of the "
            "arm plant's integrator candidates (tests/sim/test_arm_plant.py bounds the "
            "kernel's drift at 0.1 %)."),
}


# --------------------------------------------------------------------------- page


def header(run: dict) -> str:
    """Return the title and the run's header (commit, time, machine, load, versions)."""
    m, quick = run['machine'], run.get('quick', False)
    title = '# Benchmarks' + (' — quick mode (not results)' if quick else '')
    lines = [title, '',
             f'Generated by `{run["command"]}` (benchmarks/run_all.py, then '
             'benchmarks/report.py); do not edit by hand: rerun it.']
    if quick:
        lines += ['', '**Quick mode: every benchmark ran briefly and without CPU hogs, to check '
                  'the generator. These figures are not results.**']
    commit = run['commit'] + (' (dirty: uncommitted changes)' if run.get('dirty') else '')
    versions = ', '.join(f'{k} {v}' for k, v in run.get('versions', {}).items())
    rows = [['commit', commit],
            ['run (UTC)', f'{run["started_utc"]} to {run["finished_utc"]}'],
            ['CPU', f'{m["cpu_model"]}'],
            ['cores', f'{m["cores"]} ({m.get("usable_cores", m["cores"])} usable by the run)'],
            ['memory', fmt(m.get('memory_gib'), '.1f', unit='GiB')],
            ['system', m.get('system', '-')],
            ['load average (1, 5, 15 min)', f'{_load(run["load_before"])} before, '
             f'{_load(run["load_after"])} after'],
            ['versions', versions or '-'],
            ['ROS environment', ', '.join(f'{k}={v}' for k, v in run.get('ros_env', {}).items())
             or '-']]
    if run.get('note'):
        rows.append(['note', run['note']])
    return '\n'.join(lines) + '\n\n' + table(['', ''], rows)


def headline(figures: dict[str, dict]) -> list[str]:
    """Return the few figures a README quotes, one bullet each, from whatever ran."""
    out = []
    rt = figures.get('realtime', {}).get('rows', [])
    for layout, name in (('one', 'composed'), ('each', 'one process per node')):
        parts = []
        for preset in dict.fromkeys(r['preset'] for r in rt):
            cells = [f'{pct(r.get("ticks"))} / {fmt(r.get("cores"))} {r["load"]}' for r in rt
                     if r['processes'] == layout and r['preset'] == preset]
            if cells:
                parts.append(f'{preset} {", ".join(cells)}')
        if parts:
            out.append(f'Real time at 2 kHz, {name}, controller ticks in the bag / CPU cores: '
                       + '; '.join(parts) + '.')
    kills = [r for k in ('failsafe_idle', 'failsafe_hogs')
             for r in figures.get(k, {}).get('rows', []) if r['node'] == 'controller']
    if kills:
        out.append('Controller SIGKILLed, kill to zero torque: ' + '; '.join(
            f'{r["load"]}, {r.get("layout", "each")}, {r["kills"]} kills: worst '
            f'{fmt(r.get("worst"), ".1f")} ms, p99 '
            f'{fmt(r.get("p99"), ".1f")} ms, {r["misses"]} not flagged' for r in kills) + '.')
    nodes_ = figures.get('nodes')
    if nodes_ and 'composed' in nodes_:
        c = nodes_['composed']
        out.append(f'Lockstep, four nodes composed: real-time factor {fmt(c["rtf_median"])}, '
                   f"{fmt(c['of_floor'])} of rclpy's own floor.")
    warm = figures.get('core', {}).get('warm')
    if warm:
        out.append(f'Offline, {warm["seconds_simulated"]:g} s Fig. 7 run: '
                   f'{fmt(warm["best_ms"], ".0f")} ms ({fmt(warm["real_time_factor"], ".0f")}x '
                   'real time).')
    sets = [(load['hogs'], r) for load in figures.get('cli', {}).get('loads', [])
            for r in load['daemon'] if r['command'].startswith('ros2 param set')]
    if sets:
        out.append('`ros2 param set`, median: ' + ', '.join(
            f'{fmt(r["median"])} s ' + (f'beside {hogs} CPU hogs' if hogs else 'idle')
            for hogs, r in sets) + '.')
    return [f'- {line}' for line in out]


def _section(name: str, entry: dict, data: dict | None) -> str:
    title, render, what = SECTIONS[name]
    lines = [f'## {title}', '', what, '',
             f'Rerun: `{entry["command"]}` (took {entry["seconds"]:.0f} s, load average '
             f'{_load(entry.get("load_before"))} at its start).', '']
    if entry.get('returncode'):
        lines.append(f'**Failed** (exit status {entry["returncode"]}); the end of its output:')
        lines += ['', '```', *entry.get('tail', []), '```', '']
    if data is not None:
        lines.append(render(data))
    elif not entry.get('returncode'):
        lines.append('No figures: the benchmark wrote no JSON.')
    return '\n'.join(lines)


def render(run: dict, figures: dict[str, dict]) -> str:
    """Return the page from ``run`` (run.json) and ``figures`` ({name: NAME.json})."""
    parts = [header(run)]
    skipped = [n for n in SECTIONS if n not in run['benchmarks']]
    contents = [f'[{SECTIONS[n][0]}](#{_anchor(SECTIONS[n][0])})' for n in run['benchmarks']]
    parts.append('Sections: ' + ' · '.join(contents) + '.' + (
        f' Not run: {", ".join(skipped)}.' if skipped else ''))
    lines = headline(figures)
    if lines:
        parts.append('## Headline figures\n\n' + '\n'.join(lines))
    parts += [_section(n, run['benchmarks'][n], figures.get(n)) for n in run['benchmarks']]
    return '\n\n'.join(parts) + '\n'


def _anchor(title: str) -> str:
    """GitHub's heading anchor: lower case, punctuation dropped, spaces to hyphens."""
    kept = ''.join(c for c in title.lower() if c.isalnum() or c in ' -_')
    return kept.replace(' ', '-')


def write(directory: Path, out: Path) -> str:
    """Read ``directory``'s run.json and NAME.json files, write the page to ``out``."""
    run = json.loads((directory / 'run.json').read_text())
    figures = {}
    for name in run['benchmarks']:
        path = directory / f'{name}.json'
        if path.exists():
            figures[name] = json.loads(path.read_text())
    text = render(run, figures)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    return text


def main(argv=None) -> int:
    """Command line entry point; see the module docstring."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('dir', nargs='?', type=Path, default=ROOT / 'reports' / 'bench')
    p.add_argument('--out', type=Path, default=ROOT / 'docs' / 'benchmarks.md')
    args = p.parse_args(argv)
    if not (args.dir / 'run.json').exists():
        p.error(f'{args.dir / "run.json"} not found: run `make bench` first')
    write(args.dir, args.out)
    print(f'wrote {args.out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
