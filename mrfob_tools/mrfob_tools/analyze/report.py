"""Outputs of an analysis: Markdown tables, signals.csv, metrics.json, figures; compare."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
import re

import numpy as np

from mrfob_tools.bag import NoDataError
from mrfob_tools.cli import format_number, to_json

from .loading import _progress_printer, load_run, Run
from .segments import J_M_DEFAULT, K_DEFAULT, Segment, segment_run

__all__ = ['CSV_COLUMNS', 'CompareReport', 'RunReport', 'analyze_bag', 'compare_bags',
           'compare_reports', 'run_names']

CSV_COLUMNS = ('t', 'segment', 'tau_ref', 'tau_e', 'tau_err', 'u', 'tau_frc_hat', 'tau_m',
               'theta_dot', 'j_r', 'f_r', 'omega_q', 'j_e', 'd_e', 'k_e', 'q', 'tau_frc',
               'E_frc', 'E_MRFOB', 'eps_frc')


@dataclass
class RunReport:
    """Result of :func:`analyze_bag`: segments, whole-run metrics, notes and written files."""

    bag: Path
    label: str
    run: Run
    segments: list[Segment]
    overall: dict
    notes: list[str]
    files: dict[str, Path] = field(default_factory=dict)

    def to_dict(self) -> dict:
        """Return a JSON-ready dict (without the signals)."""
        return {'bag': str(self.bag), 'label': self.label, 'notes': self.notes,
                'ticks': int(self.run.t.size), 'period': self.run.period,
                'duration': float(self.run.t[-1] - self.run.t[0]) if self.run.t.size else 0.0,
                'has_ground_truth': self.run.has_truth, 'overall': self.overall,
                'segments': [s.to_dict() for s in self.segments],
                'parameter_events': [
                    {'t': t, 'node': node, 'name': name, 'value': value, 'changed': changed}
                    for t, node, name, value, changed in self.run.params]}

    def markdown(self, level: int = 1) -> str:
        """Return the metrics as Markdown (one table row per segment plus the whole run).

        ``level``: that of its top heading (3 inside a report's ``##`` section).
        """
        return _demote(_markdown(self), level)


@dataclass
class CompareReport:
    """Result of :func:`compare_bags`: one :class:`RunReport` per bag and the comparison table."""

    reports: list[RunReport]
    rows: list[dict]
    files: dict[str, Path] = field(default_factory=dict)

    def markdown(self, level: int = 1) -> str:
        """Return the comparison table as Markdown (``level``: that of its top heading)."""
        return _demote(_compare_markdown(self), level)


def _demote(text: str, level: int) -> str:
    """Shift every heading of ``text`` so that its top one is at ``level`` (1-6)."""
    extra = '#' * (level - 1)
    return '\n'.join(extra + line if line.startswith('#') else line
                     for line in text.split('\n'))


_YES_NO = {True: 'yes', False: 'no', None: '-'}  # a passivity verdict; None: not decided


def _verdict(p: dict | None) -> str:
    if p is None:
        return 'n/a'
    if not p.get('available', True):
        return 'unavailable'
    return f"{_YES_NO[p['continuous']['passive']]} / {_YES_NO[p['sampled']['passive']]}"


_MD_COLUMNS = ('segment', 't0 [s]', 't1 [s]', 'mode', 'J_r', 'f_r', 'omega_q', 'J_e', 'd_e',
               'k_e', 'RMSE tau_err [N m]', 'SSE [N m]', 'overshoot [%]', 'settling [s]',
               'E_frc [J]', 'E_MR-FOB [J]', 'min eps [J]', 'passive (cont./sampled)')


def _row(name: str, t0, t1, params: dict, met: dict, passivity) -> list[str]:
    cell = format_number
    return [name, cell(t0, '.3f'), cell(t1, '.3f'), params.get('mode', '-'),
            *(cell(params.get(k)) for k in ('J_r', 'f_r', 'omega_q', 'J_e', 'd_e', 'k_e')),
            cell(met.get('rmse_tau_err')), cell(met.get('steady_state_error')),
            cell(met.get('overshoot_pct')), cell(met.get('settling_time')),
            cell(met.get('E_frc')), cell(met.get('E_MRFOB')), cell(met.get('min_eps_frc')),
            passivity]


def _table(header: Sequence[str], rows: list[list[str]]) -> str:
    lines = ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header)]
    lines += ['| ' + ' | '.join(r) + ' |' for r in rows]
    return '\n'.join(lines)


_EVENT_COLUMNS = ('segment', 'ticks', 'excluded from RMSE', 'stale_input', 'environment_lost',
                  'saturated', 'actuator states', 'command_timeout', 'env. lost (actuator)',
                  'ground truth ticks')
_EVENT_KEYS = ('ticks', 'ticks_excluded', 'stale_input_ticks', 'environment_lost_ticks',
               'saturated_ticks', 'actuator_states', 'command_timeout_states',
               'environment_lost_states', 'ground_truth_ticks')
# What the two energy-and-passivity columns measure, so that a negative min eps next to
# "passive yes" reads as what it is, not as a contradiction.
READING = (
    '"passive (cont./sampled)" judges the MR-FOB parameters in force, before any data: the '
    "controller's passivity guard (environment and control ports of eqs. 1-2 in continuous "
    'time, Lemmas 1, 3, 4; then the sampled-data case at the measured tick period, which '
    'only warns). "min eps" measures this run: the lowest eps_frc = E_frc - E_MR-FOB (eqs. '
    '19-20) over the segment, counted from its start (the "all" row counts from the start of '
    'the run, so it need not be the lowest of the segment values); it can dip below 0 while '
    'energy the observer fed in is later dissipated, so a negative value next to "passive '
    'yes" is a transient of this run, not a contradiction; a lasting negative trend is what '
    'Fig. 4a shows for a non-passive J_r. The RMSE is over the ticks that used an input (the '
    '"excluded" ticks ran on stale input or a lost environment); energies are left out (-) '
    'where ground truth pairs with fewer than 99 % of the ticks (in real time a tick that '
    'came more than 0.9 of a period after its plant period began has none).')


def _event_rows(rep: RunReport) -> list[list[str]]:
    rows = []
    for name, met in [*((str(s.index), s.metrics) for s in rep.segments), ('all', rep.overall)]:
        rows.append([name, *(format_number(met.get(k), 'd') for k in _EVENT_KEYS)])
    return rows


def _markdown(rep: RunReport) -> str:
    rows = [_row(str(s.index), s.t0, s.t1, s.params, s.metrics, _verdict(s.passivity))
            for s in rep.segments]
    run = rep.run
    rows.append(_row('all', float(run.t[0]), float(run.t[-1] + run.period),
                     rep.segments[0].params if len(rep.segments) == 1 else {}, rep.overall,
                     ''))
    text = [f'# Analysis of {rep.bag}', '',
            f'{run.t.size} controller ticks, T = {run.period * 1e3:.4g} ms, '
            f'{float(run.t[-1]):.3f} s; units: J_r, J_e kg m^2; f_r, d_e N m s/rad; '
            'omega_q rad/s; k_e N m/rad.', '', _table(_MD_COLUMNS, rows), '', READING, '',
            '## What happened', '', _table(_EVENT_COLUMNS, _event_rows(rep)), '',
            '## Segments', '']
    text += [f'- {s.index}: {s.reason}' for s in rep.segments]
    if rep.notes:
        text += ['', '## Notes', ''] + [f'- {n}' for n in rep.notes]
    return '\n'.join(text) + '\n'


def _write_csv(run: Run, segs: list[Segment], path: Path) -> Path:
    seg = np.zeros(run.t.size)
    for s in segs:
        seg[s.i0:s.i1] = s.index
    cols = [run.t, seg] + [getattr(run, c) for c in CSV_COLUMNS[2:]]
    data = np.column_stack(cols)
    np.savetxt(path, data, delimiter=',', header=','.join(CSV_COLUMNS), comments='',
               fmt=['%.9f', '%d'] + ['%.10g'] * (len(CSV_COLUMNS) - 2))
    return path


_STATE_CHANGE = re.compile(r'^(?:controller|environment): (\S+) (.+) -> (.+)$')
_PARAMETER_SET = re.compile(r'^(?:[^.\s]+)\.(\S+) := (.+)$')


def _short(value: str) -> str:
    """Return a number of a change-point reason in 4 significant digits, other text as is."""
    try:
        return format(float(value), '.4g')
    except ValueError:
        return value


def _change_label(reason: str, before: dict) -> str:
    """Say what changed at a segment boundary, for a figure: ``J_r 0.154 → 0.2, k_e 5 → 100``.

    ``reason`` is the segment's (``Segment.reason``: parts joined by '; ', each a state change
    ``who: name a -> b`` or a parameter set ``node.name := value``); ``before`` holds the
    parameters of the previous segment, which give a parameter set its old value. A parameter
    set that a state change already shows is left out.
    """
    parts, names = [], set()
    items = [r.strip() for r in reason.split(';') if r.strip() and r.strip() != 'start of run']
    for item in items:
        m = _STATE_CHANGE.match(item)
        if m:
            names.add(m[1])
            parts.append(f'{m[1]} {_short(m[2])} \u2192 {_short(m[3])}')
    for item in items:
        if _STATE_CHANGE.match(item):
            continue
        m = _PARAMETER_SET.match(item)
        if m is None:
            parts.append(item)
        elif m[1] not in names:
            names.add(m[1])
            old = before.get(m[1])
            parts.append(f'{m[1]} {_short(str(old))} \u2192 {_short(m[2])}'
                         if isinstance(old, (int, float)) else f'{m[1]} := {_short(m[2])}')
    return ', '.join(parts)


def _file_stem(label: str) -> str:
    """``label`` as the start of a file name: letters, digits, '.', '-', runs of others '_'."""
    return re.sub(r'[^A-Za-z0-9.-]+', '_', label).strip('_') or 'run'


# The figures of one run: key (the kind of figure, the paper's that it is drawn like), its
# file in a run of its own, its title there.
_RUN_FIGURES = {'fig5': ('tracking', r'$\tau_{ref}$, $\tau_e$, $\tau_{err}$ and friction'),
                'fig7': ('changes', r'$\tau_{ref}$ and $\tau_e$ at the change points'),
                'fig4': ('energy', r'energy balance $\epsilon_{frc} = E_{frc} - E_{MR-FOB}$')}


def _figures(rep: RunReport, out: Path, protocol: str | None) -> dict[str, Path]:
    """Draw the run's figures into ``out``; their names and titles: see :func:`analyze_bag`."""
    from mrfob_tools import figures

    run = rep.run
    switches = [s.t0 for s in rep.segments[1:]]
    labels = [_change_label(s.reason, prev.params)
              for prev, s in zip(rep.segments, rep.segments[1:], strict=False)]
    label = rep.label.replace('$', r'\$')  # text, not mathtext
    if protocol is not None:
        names = {key: f'{key}.png' for key in _RUN_FIGURES}
        titles = dict.fromkeys(_RUN_FIGURES, label)
    else:
        stem = _file_stem(rep.label)
        names = {key: f'{stem}_{name}.png' for key, (name, _) in _RUN_FIGURES.items()}
        titles = {key: f'{label}: {what}' for key, (_, what) in _RUN_FIGURES.items()}
    files = {'fig5': figures.plot_fig5([run], out / names['fig5'], title=titles['fig5']),
             'fig7': figures.plot_fig7([run], out / names['fig7'], switch_times=switches,
                                       switch_labels=labels, title=titles['fig7'])}
    if run.has_truth:
        files['fig4'] = figures.plot_fig4(run, out / names['fig4'], title=titles['fig4'])
    return files


def analyze_bag(path: Path | str, out_dir: Path | str | None = None, *, recover: bool = False,
                energy: bool | None = None, J_m: float = J_M_DEFAULT, k: float = K_DEFAULT,
                merge: float = 0.02, min_step: float = 0.05, label: str | None = None,
                figures: bool = True, progress: bool = True,
                protocol: str | None = None) -> RunReport:
    """Analyse one bag; write metrics.json/.md, signals.csv and figures into ``out_dir``.

    Parameters
    ----------
    path : bag directory (or .mcap file). out_dir : output folder; None writes nothing.
    recover : read the storage sequentially even with metadata.yaml (truncated bag).
    energy : True requires ground truth (NoDataError without it); False omits the energy
        metrics; None (default) reports them when the bag has ground truth.
    J_m : actuator inertia [kg m^2] and k : series stiffness [N m/rad] for the passivity
        verdict, unless /parameter_events carry J_m and k.
    merge : change points closer than this [s] form one segment boundary.
    min_step : shortest reference step counted by the step metrics [s].
    label : run name (default: the bag's directory name). progress : print progress on
        stderr while reading.
    protocol : the paper's scenario the run follows (e.g. 'fig7', as ``experiment`` runs it):
        the figures are then named after the paper's (``fig5.png``, ``fig7.png``, ``fig4.png``
        with ground truth) and titled with the label. None (a run of its own): named and
        titled after the label, ``<label>_tracking.png`` (tau_ref, tau_e, tau_err, friction),
        ``<label>_changes.png`` (torques with each change point labelled with what changed)
        and ``<label>_energy.png`` (eps_frc). ``RunReport.files`` keys are 'fig5', 'fig7', 'fig4'
        (the paper's figure each is drawn like) either way.
    """
    path = Path(path)
    show = _progress_printer(str(path)) if progress else None
    run = load_run(path, recover=recover, label=label, progress=show)
    if energy and not run.has_truth:
        msg = f'no sim_ground_truth in {path}: energy metrics were requested'
        raise NoDataError(msg)
    segs, overall = segment_run(run, merge, min_step, J_m, k, energy is not False)
    notes = list(run.notes)
    if any(s.passivity and not s.passivity.get('available', True) for s in segs):
        notes.append(next(s.passivity['reason'] for s in segs
                          if s.passivity and not s.passivity.get('available', True)))
    elif any(s.passivity for s in segs) and not any(
            'J_m' in s.params or 'k' in s.params for s in segs):
        notes.append(f'passivity verdicts use J_m = {J_m} kg m^2, k = {k} N m/rad (not in '
                     'the bag)')
    rep = RunReport(path, run.label, run, segs, overall, notes)
    if out_dir is not None:
        _write_outputs(rep, Path(out_dir), figures, protocol)
    return rep


def _write_outputs(rep: RunReport, out: Path, figures: bool, protocol: str | None) -> None:
    """Write the outputs into a temporary sibling folder, then move them into ``out``.

    Nothing is written half-way: a failure while writing (disk full, a figure error) leaves
    ``out`` as it was and removes the temporary folder.
    """
    import shutil
    import tempfile

    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f'.{out.name}.', suffix='.partial', dir=out.parent))
    try:
        files = {'metrics.json': tmp / 'metrics.json', 'metrics.md': tmp / 'metrics.md'}
        files['metrics.json'].write_text(to_json(rep.to_dict()) + '\n')
        files['metrics.md'].write_text(rep.markdown())
        files['signals.csv'] = _write_csv(rep.run, rep.segments, tmp / 'signals.csv')
        if figures:
            files.update(_figures(rep, tmp, protocol))
        out.mkdir(exist_ok=True)
        for key, f in files.items():
            rep.files[key] = f.replace(out / f.name)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


_CMP_COLUMNS = ('run', *_MD_COLUMNS)


def _compare_markdown(cmp: CompareReport) -> str:
    rows = [[r['run'], *r['cells']] for r in cmp.rows]
    text = ['# Comparison', '', _table(_CMP_COLUMNS, rows), '']
    for rep in cmp.reports:
        if rep.notes:
            text += [f'- {rep.label}: {n}' for n in rep.notes]
    return '\n'.join(text) + '\n'


def run_names(paths: Sequence[Path | str], labels: Sequence[str] | None = None) -> list[str]:
    """Return the runs' names (``labels``, then the bags' folder names), made unique.

    These are the labels :func:`compare_bags` gives the runs and the names of their folders.
    """
    labels = list(labels) if labels else []
    names = labels + [Path(p).name for p in paths[len(labels):]]
    seen: dict[str, int] = {}
    for i, name in enumerate(names):
        if name in seen:
            seen[name] += 1
            names[i] = f'{name}_{seen[name]}'
        else:
            seen[name] = 0
    return names


def compare_bags(paths: Sequence[Path | str], out_dir: Path | str | None = None, *,
                 labels: Sequence[str] | None = None, **kwargs) -> CompareReport:
    """Analyse several bags and put them side by side (Fig. 7 panels plus one table).

    ``kwargs`` go to :func:`analyze_bag`; each bag's own outputs go to ``out_dir/<name>/``
    (:func:`run_names`); then :func:`compare_reports`.
    """
    if not paths:
        msg = 'compare needs at least one bag'
        raise NoDataError(msg)
    out = None if out_dir is None else Path(out_dir)
    reports = [analyze_bag(p, None if out is None else out / name, label=name, **kwargs)
               for p, name in zip(paths, run_names(paths, labels), strict=True)]
    return compare_reports(reports, out, figures=kwargs.get('figures', True),
                           protocol=kwargs.get('protocol'))


def compare_reports(reports: Sequence[RunReport], out_dir: Path | str | None = None, *,
                    figures: bool = True, protocol: str | None = None) -> CompareReport:
    """Put analysed runs side by side: one table, comparison.md/.json and two figures.

    The side-by-side figures are ``fig7_compare.png`` and ``fig5_compare.png`` for a paper
    scenario (``protocol``), ``comparison_changes.png`` and ``comparison_tracking.png``
    otherwise (``CompareReport.files`` keys 'fig7_compare' and 'fig5_compare' either way).
    """
    if not reports:
        msg = 'compare needs at least one run'
        raise NoDataError(msg)
    reports = list(reports)
    out = None if out_dir is None else Path(out_dir)
    rows = []
    for rep in reports:
        for s in rep.segments:
            rows.append({'run': rep.label, 'segment': s.index,
                         'cells': _row(str(s.index), s.t0, s.t1, s.params, s.metrics,
                                       _verdict(s.passivity)),
                         'params': s.params, 'metrics': s.metrics, 'passivity': s.passivity})
        rows.append({'run': rep.label, 'segment': 'all',
                     'cells': _row('all', float(rep.run.t[0]),
                                   float(rep.run.t[-1] + rep.run.period), {}, rep.overall, ''),
                     'params': {}, 'metrics': rep.overall, 'passivity': None})
    cmp = CompareReport(reports, rows)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        cmp.files['comparison.md'] = out / 'comparison.md'
        cmp.files['comparison.md'].write_text(cmp.markdown())
        cmp.files['comparison.json'] = out / 'comparison.json'
        cmp.files['comparison.json'].write_text(to_json(
            [{k: v for k, v in r.items() if k != 'cells'} for r in rows]) + '\n')
        if figures:
            from mrfob_tools import figures as plots

            first = reports[0]
            env_cuts = [s for s in first.segments[1:] if 'environment' in s.reason]
            env_labels = []
            for s in [first.segments[0], *env_cuts]:
                env_labels.append(f'k_e = {format_number(s.params.get("k_e"))}'
                                  if 'k_e' in s.params
                                  else '')
            paper = protocol is not None
            title = '' if paper else f'Comparison: {", ".join(r.label for r in reports)}'
            cmp.files['fig7_compare'] = plots.plot_fig7(
                [r.run for r in reports],
                out / ('fig7_compare.png' if paper else 'comparison_changes.png'),
                switch_times=[s.t0 for s in env_cuts], env_labels=env_labels, title=title)
            cmp.files['fig5_compare'] = plots.plot_fig5(
                [r.run for r in reports],
                out / ('fig5_compare.png' if paper else 'comparison_tracking.png'), title=title)
    return cmp
