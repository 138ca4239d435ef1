"""The paper's Fig. 7 claims, checked for both forms of the PD derivative, and what would fix them.

The paper's PD ("P = 5 and D = 0.1") does not say whether D acts on tau_err or on tau_e
(:mod:`mrfob_control.core.pd`). :func:`compare_forms` runs the Fig. 7 scenario offline once
per form and measures each controller per environment window; :func:`check_claims` states
the paper's Section V-B claims as rules on those numbers:

- 7a  PD: "evident static errors that may manifest differently depending on the environment":
      |SSE| >= EVIDENT_SSE in both windows, differing by >= ENV_DIFFER (relative);
- 7b  model-based: reduces them (below PD's in both) but "still exhibits static errors"
      (>= EVIDENT_SSE in one window at least);
- 7c  MR-FOB f_r = 0: "static errors disappear" (|SSE| <= NULL_SSE in both), "oscillatory
      behaviour when interacting with a soft environment" (soft overshoot > NON_OSCILLATORY);
- 7d  MR-FOB f_r = f_m: "null steady-state error and non-oscillatory responses in both
      environments" (|SSE| <= NULL_SSE, overshoot <= NON_OSCILLATORY in both), "the only
      solution" doing both, and it "helps to reduce overshoot and settling time" against 7c
      (lower in both windows).

The thresholds are 1 % (null) and 2.5 % (evident) of the 0.4 N m steps, and an overshoot
within the 5 % settling band for "non-oscillatory" (a pole pair without zeros: damping ratio
>= 0.69). :func:`damping` gives the linear loop's dominant mode (:mod:`linear_loop`, Table I
values) and :func:`remedies` the smallest f_r and D that bring the linear overshoot within
the band in both environments, each checked on the offline runner.
"""

from __future__ import annotations

from collections.abc import Sequence
import dataclasses
from dataclasses import dataclass
import math
from pathlib import Path

import numpy as np

from mrfob_control.core.pd import DERIVATIVE_ON
from mrfob_tools import metrics as m
from mrfob_tools.cli import format_number
from mrfob_tools.linear_loop import closed_loop, dominant_poles, overshoot_pct, \
    second_order_zeta
from mrfob_tools.offline.runner import simulate
from mrfob_tools.offline.scenario import Scenario, with_derivative_on
from mrfob_tools.reproduce import metric_rows

__all__ = ['EVIDENT_SSE', 'NON_OSCILLATORY', 'NULL_SSE', 'Claim', 'check_claims',
           'compare_forms', 'damping', 'figure', 'markdown', 'remedies']

NULL_SSE = 0.004  # [N m] "null" static error: 1 % of the 0.4 N m step
EVIDENT_SSE = 0.01  # [N m] "evident" static error: 2.5 % of the step
ENV_DIFFER = 0.1  # static errors "differ" with the environment: by 10 % of the larger
NON_OSCILLATORY = 5.0  # [%] largest mean overshoot of a "non-oscillatory" response
ZETA_NON_OSCILLATORY = second_order_zeta(NON_OSCILLATORY)  # 0.690
ROLES = ('PD', 'model', 'f_r = 0', 'f_r = f_m')  # the four controllers of Fig. 7 a-d


@dataclass(frozen=True)
class Claim:
    """One claim of the paper about Fig. 7 and its verdict per derivative form."""

    key: str  # '7a' ... '7d'
    text: str  # the paper's claim, in short
    rule: str  # the rule checked
    holds: dict  # form -> bool
    numbers: dict  # form -> the numbers the verdict rests on (text)


def _roles(scenario: Scenario) -> dict[str, int]:
    """Return the index of each Fig. 7 controller in ``scenario`` (ValueError if not Fig. 7)."""
    cs = [c.params for c in scenario.controllers]
    comp = [c.compensation for c in cs]
    if comp != ['none', 'model', 'mrfob', 'mrfob'] or not cs[2].f_r == 0.0 < cs[3].f_r:
        msg = (f'{scenario.name}: not the Fig. 7 set of controllers (PD, model-based, MR-FOB '
               f'f_r = 0, MR-FOB f_r > 0), got {", ".join(c.label for c in scenario.controllers)}')
        raise ValueError(msg)
    return dict(zip(ROLES, range(4), strict=True))


def _windows(scenario: Scenario) -> list[str]:
    names = [w['name'] for w in scenario.metrics.get('windows', ())]
    if len(names) != 2:
        msg = f'{scenario.name}: Fig. 7 needs two environment windows, got {names}'
        raise ValueError(msg)
    return names


def _form_rows(scenario: Scenario, results) -> list[dict]:
    """:func:`metric_rows` plus, per window, the median overshoot [%] and peak |tau_m| [N m]."""
    rows = metric_rows(scenario, results)
    md = float(scenario.metrics.get('min_segment', 0.0))
    by = {(c.label, w['name']): (r, w) for c, r in zip(scenario.controllers, results,
                                                         strict=True)
          for w in scenario.metrics.get('windows', ())}
    for row in rows:
        if (row['controller'], row['window']) not in by:
            continue
        r, w = by[(row['controller'], row['window'])]
        mask = m.window(r.t, float(w['t0']), float(w['t1']))
        ov = m.overshoot(r.t[mask], r.tau_ref[mask], r.tau_e[mask], md)
        ov = ov[np.isfinite(ov)]
        row['overshoot_median'] = float(np.median(ov)) if ov.size else math.nan
        row['tau_m_peak'] = float(np.max(np.abs(r.tau_m[mask])))
    return rows


def compare_forms(scenario: Scenario, plant=None) -> dict[str, list[dict]]:
    """Run ``scenario`` offline with each derivative form; return form -> metric rows.

    The rows are :func:`mrfob_tools.reproduce.metric_rows` (per controller and window:
    rmse, sse, overshoot, settling, settled, E_env) with, per window, overshoot_median [%]
    and tau_m_peak [N m]; ``plant`` replaces the scenario's (e.g. the nodes' split coupling).
    """
    plant = scenario.plant if plant is None else plant
    out = {}
    for form in DERIVATIVE_ON:
        sc = dataclasses.replace(with_derivative_on(scenario, form), plant=plant)
        results = [simulate(plant, c.params, sc.reference, label=c.label)
                   for c in sc.controllers]
        out[form] = _form_rows(sc, results)
    return out


def _table(rows: list[dict], labels: Sequence[str], windows: Sequence[str]) -> dict:
    """Return {(role, window): row}."""
    by = {(r['controller'], r['window']): r for r in rows}
    return {(role, w): by[(label, w)] for role, label in zip(ROLES, labels, strict=True)
            for w in windows}


def _n(x, fmt: str = '.4f') -> str:
    return format_number(x, fmt)


def check_claims(scenario: Scenario, forms: dict[str, list[dict]]) -> list[Claim]:
    """Return the Fig. 7 claims (module docstring) with their verdicts for each form."""
    _roles(scenario)
    soft, stiff = ws = _windows(scenario)
    labels = [c.label for c in scenario.controllers]
    claims: dict[str, dict] = {}
    for form, rows in forms.items():
        t = _table(rows, labels, ws)

        def sse(role, w, t=t):
            return t[(role, w)]['sse']

        def ovs(role, w, t=t):
            return t[(role, w)]['overshoot_median']

        def settle(role, w, t=t):
            return t[(role, w)]['settling']

        pair = {r: f'{_n(sse(r, soft))} / {_n(sse(r, stiff))} N m' for r in ROLES}
        over = {r: f'{_n(ovs(r, soft), ".1f")} / {_n(ovs(r, stiff), ".1f")} %' for r in ROLES}
        a, b = sse('PD', soft), sse('PD', stiff)
        verdicts = {
            '7a': (min(a, b) >= EVIDENT_SSE and abs(a - b) >= ENV_DIFFER * max(a, b),
                   f'PD {pair["PD"]}'),
            '7b': (all(sse('model', w) < sse('PD', w) for w in ws)
                   and max(sse('model', w) for w in ws) >= EVIDENT_SSE,
                   f'model {pair["model"]} against PD {pair["PD"]}'),
            '7c': (all(sse('f_r = 0', w) <= NULL_SSE for w in ws)
                   and ovs('f_r = 0', soft) > NON_OSCILLATORY,
                   f'{pair["f_r = 0"]}, overshoot {over["f_r = 0"]}'),
            '7d': (all(sse('f_r = f_m', w) <= NULL_SSE and ovs('f_r = f_m', w)
                       <= NON_OSCILLATORY for w in ws),
                   f'{pair["f_r = f_m"]}, overshoot {over["f_r = f_m"]}'),
            '7d only': (all(not all(sse(r, w) <= NULL_SSE and ovs(r, w) <= NON_OSCILLATORY
                                    for w in ws) for r in ROLES[:3]),
                        'overshoot ' + ', '.join(f'{r} {over[r]}' for r in ROLES[:3])),
            '7d vs 7c': (all(ovs('f_r = f_m', w) < ovs('f_r = 0', w)
                             and settle('f_r = f_m', w) < settle('f_r = 0', w) for w in ws),
                         f'overshoot {over["f_r = f_m"]} against {over["f_r = 0"]}; '
                         f'settling {_n(settle("f_r = f_m", soft), ".2f")} / '
                         f'{_n(settle("f_r = f_m", stiff), ".2f")} s against '
                         f'{_n(settle("f_r = 0", soft), ".2f")} / '
                         f'{_n(settle("f_r = 0", stiff), ".2f")} s'),
        }
        for key, (ok, text) in verdicts.items():
            claims.setdefault(key, {'holds': {}, 'numbers': {}})
            claims[key]['holds'][form] = bool(ok)
            claims[key]['numbers'][form] = text
    texts = {
        '7a': ('PD: evident static errors, different in each environment',
               f'abs(SSE) >= {EVIDENT_SSE} N m in both, differing by >= {ENV_DIFFER:.0%}'),
        '7b': ('model-based: smaller static errors than PD, but still some',
               f'abs(SSE) below PD in both, >= {EVIDENT_SSE} N m in one'),
        '7c': ('MR-FOB f_r = 0: static errors disappear; oscillates on the soft environment',
               f'abs(SSE) <= {NULL_SSE} N m in both; soft median overshoot > '
               f'{NON_OSCILLATORY:g} %'),
        '7d': ('MR-FOB f_r = f_m: null static error, non-oscillatory in both environments',
               f'abs(SSE) <= {NULL_SSE} N m and median overshoot <= {NON_OSCILLATORY:g} % '
               'in both'),
        '7d only': ('f_r = f_m is the only one with both',
                    'no other controller meets the 7d rule'),
        '7d vs 7c': ('friction shaping reduces overshoot and settling time against f_r = 0',
                     'both lower in both environments'),
    }
    return [Claim(key, *texts[key], claims[key]['holds'], claims[key]['numbers'])
            for key in texts]


def _plant_numbers(scenario: Scenario) -> tuple[float, float, float]:
    """Return J_m, k, f_m of the scenario's plant (f_m = 0 for a friction without one)."""
    act = scenario.plant.actuator
    return act.J_m, act.k, float(getattr(scenario.plant.friction, 'f_m', 0.0))


def _environments(scenario: Scenario):
    """Return the environment in force at the start of each window."""
    env = scenario.plant.environment
    out = []
    for w in scenario.metrics['windows']:
        i = int(np.searchsorted(np.asarray(env.times), float(w['t0']), side='right')) - 1
        out.append(env.params[i])
    return out


def _loop(scenario: Scenario, params, env):
    J_m, k, f_m = _plant_numbers(scenario)
    return closed_loop(J_m, k, f_m, env.J_e, env.damping, env.k_e, params)


def damping(scenario: Scenario) -> list[dict]:
    """Return, per controller and window, the linear loop's dominant mode and overshoots.

    Keys: controller, window, zeta, omega_n [rad/s] (the same for both forms: the form moves
    zeros, not poles) and overshoot_<form> [%] of the linear step response.
    """
    rows = []
    for spec in scenario.controllers:
        for w, env in zip(_windows(scenario), _environments(scenario), strict=True):
            row = {'controller': spec.label, 'window': w}
            for form in DERIVATIVE_ON:
                p = dataclasses.replace(spec.params, pd=dataclasses.replace(
                    spec.params.pd, derivative_on=form))
                sys = _loop(scenario, p, env)
                mode = dominant_poles(sys)
                row.update(zeta=mode.zeta, omega_n=mode.omega_n)
                row[f'overshoot_{form}'] = overshoot_pct(sys, n=4001)
            rows.append(row)
    return rows


def _smallest(values: np.ndarray, ok) -> float | None:
    """Smallest value in [values[0], values[-1]] for which ``ok`` holds, to 1e-3 (None: none).

    A scan over ``values`` finds the first that passes, bisection the edge below it
    (the overshoots fall monotonically there).
    """
    prev = None
    for v in values:
        if ok(v):
            if prev is None:
                return float(v)
            lo, hi = prev, float(v)
            while hi - lo > 1e-3:
                mid = 0.5 * (lo + hi)
                lo, hi = (lo, mid) if ok(mid) else (mid, hi)
            return hi
        prev = float(v)
    return None


def remedies(scenario: Scenario, plant=None) -> list[dict]:
    """Return, per form, the smallest f_r and D that make MR-FOB f_r = f_m non-oscillatory.

    The f_r = f_m controller with f_r raised (D as in the scenario) or D raised (f_r as in
    the scenario) until its linear loop overshoots <= NON_OSCILLATORY % in both windows; that
    value, rounded up to 0.01, is then run on the offline runner (``plant``: the scenario's by
    default) and raised by 0.01 until the run meets claim 7d's rule as well (median overshoot
    and |SSE| in both windows). Keys: form, parameter, linear (the linear loop's value; None:
    none up to f_r = 10 N m s/rad or D = 2 s), value (the offline runner's; None: not within
    +0.3), zeta (the dominant mode's, worst window, at ``linear``), and for ``value``
    overshoot_<window> (median) [%], sse_<window> [N m], rmse [N m] and tau_m_peak [N m].
    """
    base = scenario.controllers[_roles(scenario)['f_r = f_m']].params
    envs = _environments(scenario)
    windows = _windows(scenario)
    plant = scenario.plant if plant is None else plant
    sc = dataclasses.replace(scenario, plant=plant)
    grids = {'f_r': np.arange(base.f_r, 10.0 + 1e-9, 0.25),
             'D': np.arange(base.pd.D, 2.0 + 1e-9, 0.05)}
    out = []
    for form in DERIVATIVE_ON:
        for name, grid in grids.items():
            def params(v, name=name, form=form):
                pd = dataclasses.replace(base.pd, derivative_on=form,
                                         **({'D': v} if name == 'D' else {}))
                return dataclasses.replace(base, pd=pd, **({'f_r': v} if name == 'f_r' else {}))

            def linear_ok(v, params=params):
                return all(overshoot_pct(_loop(scenario, params(v), e), n=4001)
                           <= NON_OSCILLATORY for e in envs)

            def offline(v, params=params):
                spec = dataclasses.replace(scenario.controllers[3], params=params(v))
                r = simulate(plant, spec.params, sc.reference, label=spec.label)
                rows = _form_rows(dataclasses.replace(sc, controllers=(spec,)), [r])
                return {row['window']: row for row in rows}

            row = {'form': form, 'parameter': name, 'linear': None, 'value': None}
            found = _smallest(grid, linear_ok)
            if found is not None:
                row['linear'] = v = math.ceil(found * 100.0 - 1e-9) / 100.0
                row['zeta'] = min(dominant_poles(_loop(scenario, params(v), e)).zeta
                                  for e in envs)
                for _ in range(31):
                    res = offline(v)
                    if all(res[w]['overshoot_median'] <= NON_OSCILLATORY
                           and res[w]['sse'] <= NULL_SSE for w in windows):
                        row['value'] = v
                        row.update({f'overshoot_{w}': res[w]['overshoot_median']
                                    for w in windows})
                        row.update({f'sse_{w}': res[w]['sse'] for w in windows})
                        row['rmse'] = res['all']['rmse']
                        row['tau_m_peak'] = max(res[w]['tau_m_peak'] for w in windows)
                        break
                    v = round(v + 0.01, 2)
            out.append(row)
    return out


# Close-up lengths [s] after a step: the soft environment rings at ~2 Hz, the stiff at ~8 Hz.
_CLOSE_UP = (1.5, 0.5)


def figure(scenario: Scenario, path, plant=None) -> Path:
    """Draw MR-FOB f_r = f_m with D on the error and on the measurement: one step per window.

    The third step of each environment window (the first ones still carry the start and the
    environment switch), tau_e and tau_m of both forms (:func:`figures.plot_steps`).
    """
    from mrfob_tools import figures

    plant = scenario.plant if plant is None else plant
    spec = scenario.controllers[_roles(scenario)['f_r = f_m']]
    runs = {}
    for form in DERIVATIVE_ON:
        p = dataclasses.replace(spec.params, pd=dataclasses.replace(spec.params.pd,
                                                                    derivative_on=form))
        runs[f'D on the {form}'] = simulate(plant, p, scenario.reference, label=spec.label)
    r = next(iter(runs.values()))
    steps = r.t[1:][np.diff(r.tau_ref) != 0.0]
    windows = []
    for w, length in zip(scenario.metrics['windows'], _CLOSE_UP, strict=True):
        inside = steps[(steps > float(w['t0'])) & (steps < float(w['t1']))]
        t_step = float(inside[min(2, inside.size - 1)])
        windows.append((t_step - 0.05 * length, t_step + length,
                        f'{w["name"]}: step at {t_step:.2f} s'))
    return figures.plot_steps(runs, path, windows, title=f'{spec.label}: where D acts')


def markdown(scenario: Scenario, forms: dict[str, list[dict]], claims: list[Claim],
             modes: list[dict], fixes: list[dict], level: int = 2) -> str:
    """Return the comparison, the claims, the damping and the remedies as Markdown."""
    h = '#' * level
    ws = _windows(scenario)
    lines = [f'{h} Both derivative forms, per controller and environment', '',
             '| controller | environment | D on | RMSE tau_err [N m] | steady-state err [N m] '
             '| overshoot mean / median [%] | settling [s] | settled | E_env [J] | '
             'peak abs(tau_m) [N m] |', '|' + '---|' * 10]
    by = {form: {(r['controller'], r['window']): r for r in rows}
          for form, rows in forms.items()}
    for spec in scenario.controllers:
        for w in ws:
            for form in forms:
                r = by[form][(spec.label, w)]
                lines.append(f'| {spec.label} | {w} | {form} | {_n(r["rmse"])} | '
                             f'{_n(r["sse"])} | {_n(r["overshoot"], ".1f")} / '
                             f'{_n(r["overshoot_median"], ".1f")} | '
                             f'{_n(r["settling"], ".3f")} | {r["settled"]} | '
                             f'{_n(r["E_env"], ".4f")} | {_n(r["tau_m_peak"], ".2f")} |')
    lines += ['', 'Steady-state error: mean |tau_ref - tau_e| over the last 20 % of each step; '
              'overshoot (mean and median over the steps) and settling (5 % band, mean over '
              'the steps that settled); E_env: the energy the spring put into the '
              "environment, int max(tau_e q', 0) dt. The first stiff step starts at the "
              'environment switch, with q still at its soft deflection: its overshoot is the '
              "switch's transient more than the step's, so the claims below take the median "
              'overshoot (a typical step).',
              '', f"{h} The paper's Fig. 7 claims under each form", '',
              '| | claim | rule | ' + ' | '.join(f'D on the {f}' for f in forms) + ' |',
              '|' + '---|' * (3 + len(forms))]
    for c in claims:
        cells = [f'{"holds" if c.holds[f] else "**fails**"}: {c.numbers[f]}' for f in forms]
        lines.append(f'| {c.key} | {c.text} | {c.rule} | ' + ' | '.join(cells) + ' |')
    lines += ['', 'SSE: mean |steady-state error| (soft / stiff); overshoot: median (soft / '
              'stiff).', '', f'{h} The linear loop (Table I values, viscous friction only)', '',
              'Dominant mode of tau_e / tau_ref (the mode with the largest weight in the step '
              'response; the same for both forms, which move zeros, not poles) and the linear '
              f'step response\'s overshoot. "Non-oscillatory" (<= {NON_OSCILLATORY:g} %) '
              f'needs a damping ratio of about {ZETA_NON_OSCILLATORY:.2f} or more.', '',
              '| controller | environment | zeta | omega_n [rad/s] | ' +
              ' | '.join(f'linear overshoot, D on {f} [%]' for f in DERIVATIVE_ON) + ' |',
              '|' + '---|' * (4 + len(DERIVATIVE_ON))]
    for r in modes:
        lines.append(f'| {r["controller"]} | {r["window"]} | {r["zeta"]:.3f} | '
                     f'{r["omega_n"]:.1f} | ' +
                     ' | '.join(f'{r[f"overshoot_{f}"]:.1f}' for f in DERIVATIVE_ON) + ' |')
    lines += ['', f'{h} What makes MR-FOB f_r = f_m non-oscillatory', '',
              f'The smallest f_r (D kept) or D (f_r kept) for which the linear loop overshoots '
              f'<= {NON_OSCILLATORY:g} % in both environments, then the value for which the '
              "offline runner (the scenario's friction) meets claim 7d too, and that run.", '',
              '| D on | raise | linear loop | zeta (worst) | offline runner | median overshoot '
              + ' / '.join(ws) + ' [%] | steady-state err ' + ' / '.join(ws) +
              ' [N m] | RMSE [N m] | peak abs(tau_m) [N m] |', '|' + '---|' * 9]
    for r in fixes:
        unit = ' N m s/rad' if r['parameter'] == 'f_r' else ' s'
        if r['linear'] is None:
            top = '10 N m s/rad' if r['parameter'] == 'f_r' else '2 s'
            lines.append(f'| {r["form"]} | {r["parameter"]} | none up to {top} | | | | | | |')
            continue
        head = (f'| {r["form"]} | {r["parameter"]} | {r["linear"]:g}{unit} | '
                f'{r["zeta"]:.2f} | ')
        if r['value'] is None:
            lines.append(head + f'not up to {r["linear"] + 0.3:g}{unit} | | | | |')
            continue
        lines.append(head + f'{r["value"]:g}{unit} | ' +
                     ' / '.join(_n(r[f'overshoot_{w}'], '.1f') for w in ws) + ' | ' +
                     ' / '.join(_n(r[f'sse_{w}']) for w in ws) + f' | {_n(r["rmse"])} | '
                     f'{_n(r["tau_m_peak"], ".2f")} |')
    return '\n'.join(lines) + '\n'
