"""The arm experiment's report: Markdown tables and a JSON of every number.

:func:`markdown` writes the tables (force per surface, torque per joint, MR-FOB against PD
joint by joint, the outer loop's model error, the guard question); :func:`as_json` the same
numbers for scripts.
"""

from __future__ import annotations

from collections.abc import Sequence
import dataclasses

import numpy as np

from mrfob_sim.core.arm import ARM_JOINTS
from mrfob_tools.arm.metrics import ArmMetrics
from mrfob_tools.arm.passivity import GuardRow
from mrfob_tools.arm.protocol import ArmProtocol
from mrfob_tools.cli import format_number

__all__ = ['NodeRow', 'as_json', 'markdown', 'mrfob_against_pd', 'nodes_markdown']


def _n(x, spec='.3g') -> str:
    return format_number(x, spec)


def _table(head: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    return ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head),
            *('| ' + ' | '.join(r) + ' |' for r in rows)]


def mrfob_against_pd(metrics: Sequence[ArmMetrics]) -> list[dict]:
    """Per MR-FOB run and joint: its torque errors next to PD's and whether they are lower."""
    pd = next(a for a in metrics if a.label == 'PD')
    out = []
    for a in metrics:
        if 'MR-FOB' not in a.label:
            continue
        for j, name in enumerate(ARM_JOINTS):
            out.append({'controller': a.label, 'joint': name,
                        'rmse': a.rmse_tau[j], 'rmse_pd': pd.rmse_tau[j],
                        'rmse_sine': a.rmse_tau_sine[j], 'rmse_sine_pd': pd.rmse_tau_sine[j],
                        'static': a.static_tau[j], 'static_pd': pd.static_tau[j]})
    return out


def markdown(protocol: ArmProtocol, metrics: Sequence[ArmMetrics],
             model_error: Sequence[ArmMetrics], mass_factor: float, guard: Sequence[GuardRow],
             figures: Sequence[str], elapsed: float, cpu: float, command: str) -> str:
    """Return the report as Markdown."""
    lines = ['# Six-joint SEA arm under an MR-FOB per joint (offline)', '',
             f'Command: `{command}`; {elapsed:.0f} s of wall time, {cpu:.0f} s of CPU time '
             '(all processes). Model, protocol and how to read the numbers: docs/arm.md.', '']
    s_soft, s_stiff = protocol.surface('soft'), protocol.surface('stiff')
    lines += [f'Protocol per surface window ({protocol.window:g} s): F_d steps '
              f'{", ".join(f"{f:g}" for f in protocol.step_levels)} N '
              f'({protocol.step_duration:g} s each), then F_d = {protocol.sine_offset:g} - '
              f'{protocol.sine_amplitude:g} cos(2 pi {protocol.sine_frequency:g} Hz t) for '
              f'{protocol.sine_duration:g} s; soft surface k_e = {s_soft.k_e:g} N/m, d_e = '
              f'{s_soft.d_e:.3g} N s/m, then stiff k_e = {s_stiff.k_e:g} N/m, d_e = '
              f'{s_stiff.d_e:.3g} N s/m; controllers at {protocol.rate_hz:g} Hz, arm RK4 step '
              f'{protocol.arm.h:g} s; friction of Table I (validation column, eq. 21) at every '
              'rotor.', '']
    # -- force ------------------------------------------------------------------------------
    lines += ['## End-effector force', '',
              'RMSE of F_d - F over the window and over its sine; static error: mean over the '
              'steps of |F_d - mean F| over the last 20 % of each; overshoot: mean over the '
              'steps of >= 1 N; E_env: energy that went into the surface.', '']
    head = ['controller']
    for w in metrics[0].windows:
        head += [f'{w.surface} RMSE [N]', f'{w.surface} sine RMSE [N]',
                 f'{w.surface} static [N]', f'{w.surface} overshoot [%]',
                 f'{w.surface} E_env [mJ]']
    rows = []
    for a in metrics:
        r = [a.label]
        for w in a.windows:
            r += [_n(w.rmse_F), _n(w.rmse_F_sine), _n(w.static_F), _n(w.overshoot, '.0f'),
                  _n(1e3 * w.E_env)]
        rows.append(r)
    lines += _table(head, rows) + ['']
    # -- joints -----------------------------------------------------------------------------
    lines += ['## Joint torque tracking', '',
              'RMSE of tau_ref - tau_s per joint [N m]: whole run / over the sines only / '
              'static (mean over the steps of |mean error| over their last 20 %).', '']
    head = ['controller', *ARM_JOINTS]
    rows = [[a.label, *(f'{_n(a.rmse_tau[j])} / {_n(a.rmse_tau_sine[j])} / '
                        f'{_n(a.static_tau[j], ".2g")}' for j in range(len(ARM_JOINTS)))]
            for a in metrics]
    lines += _table(head, rows) + ['']
    # -- MR-FOB against PD ------------------------------------------------------------------
    cmp = mrfob_against_pd(metrics)
    lines += ['## MR-FOB against PD, joint by joint', '',
              'Ratio MR-FOB / PD of the joint-torque error (< 1: MR-FOB lower).', '']
    head = ['controller', 'measure', *ARM_JOINTS]
    rows = []
    for label in dict.fromkeys(c['controller'] for c in cmp):
        mine = [c for c in cmp if c['controller'] == label]
        for what, a, b in (('RMSE, whole run', 'rmse', 'rmse_pd'),
                           ('RMSE, sines', 'rmse_sine', 'rmse_sine_pd'),
                           ('static error', 'static', 'static_pd')):
            rows.append([label, what, *(_n(c[a] / c[b], '.2g') for c in mine)])
    lines += _table(head, rows) + ['']
    pd = next(a for a in metrics if a.label == 'PD')
    for a in metrics:
        if 'MR-FOB' not in a.label:
            continue
        worse = [ARM_JOINTS[j] for j in range(len(ARM_JOINTS))
                 if not a.rmse_tau[j] < pd.rmse_tau[j]]
        worse_static = [ARM_JOINTS[j] for j in range(len(ARM_JOINTS))
                        if not a.static_tau[j] < pd.static_tau[j]]
        static = all(w.static_F < p.static_F for w, p in zip(a.windows, pd.windows,
                                                              strict=True))

        def joints(names):
            return 'every joint' if not names else 'every joint but ' + ', '.join(names)

        lines.append(f'- {a.label}: static end-effector force error '
                     f'{"below" if static else "NOT below"} PD\'s on every surface; '
                     f"joint-torque RMSE below PD's on {joints(worse)} (whole run), static "
                     f"joint-torque error below PD's on {joints(worse_static)}.")
    lines += ['', 'Where the whole-run RMSE is not lower, it is the steps: a 6 N step of F_d is '
              "a step of tau_ref of up to 2.3 N m, and the steps' transients (the PD and the "
              'arm, alike for every compensation) dominate the RMSE; over the '
              "sines, without steps, friction is what is left. PD's static torque error is "
              'wherever stiction stopped the rotor (up to f_s / (1 + P) = 0.07 N m, small on a '
              "joint by chance); MR-FOB's is a few mN m on every joint, the slow, lightly "
              'damped motion of the pose hold not yet settled over the last 20 % of a step.',
              '']
    # -- model error ------------------------------------------------------------------------
    if model_error:
        lines += ['## Outer loop with a model error', '',
                  "The same protocol with the outer loop's own model given every link's mass "
                  f'and inertia x {mass_factor:g} (the plant keeps the true ones): g_hat(q) is '
                  'wrong, the joints track a wrong tau_ref, and the force error is what statics '
                  'makes of it. Nothing in the joint controllers can see this error.', '']
        head = ['controller', *(f'{w.surface} static [N]' for w in model_error[0].windows),
                *(f'{w.surface} RMSE [N]' for w in model_error[0].windows)]
        rows = [[a.label, *(_n(w.static_F) for w in a.windows),
                 *(_n(w.rmse_F) for w in a.windows)] for a in model_error]
        lines += _table(head, rows) + ['']
    # -- guard ------------------------------------------------------------------------------
    if guard:
        lines += ['## The passivity guard on the coupled arm (stiff surface)', '',
                  'MR-FOB f_r = 0 at every joint, one joint forced past the guard. Guard: the '
                  "controller's rule for that joint alone (accepted = continuous-time "
                  'environment and control ports passive); PD-closed: the environment port '
                  'with the PD closed; sampled: the environment port at 2 kHz. Measured: '
                  'min eps_frc = E_frc - E_MR-FOB (< 0: the observer put more energy into the '
                  "joint than its friction dissipated), the largest |F_d - F| over the run's "
                  "last 2 s, the RMSE of that joint's torque, the energy into the surface.", '']
        head = ['run', 'friction', 'J_r/J_m', 'guard', 'PD-closed', 'sampled', 'tracks',
                'max abs(F_d - F) [N]', 'joint RMSE [N m]', 'min eps_frc joint [J]',
                'min eps_frc others [J]', 'E_env [mJ]']
        rows = [[g.label, g.friction, _n(g.ratio), 'accepts' if g.accepted else 'rejects',
                 'passive' if g.pd_closed_passive else 'not', 'passive' if g.sampled_passive
                 else 'not', 'yes' if g.tracks else 'NO', _n(g.max_force_error),
                 _n(g.rmse_tau_joint), _n(g.min_eps_joint), _n(g.min_eps_others),
                 _n(1e3 * g.E_env)] for g in guard]
        lines += _table(head, rows) + ['']
    lines += ['## Figures', '', *(f'- `{f}`' for f in figures), '']
    return '\n'.join(lines)


@dataclasses.dataclass(frozen=True)
class NodeRow:
    """One controller through the nodes in lockstep: the bag against the offline run."""

    label: str
    ticks: int  # controller ticks read back from the bag
    equal: tuple[str, ...]  # series equal to the offline run bit for bit
    differ: tuple[tuple[str, float], ...]  # (series, largest |bag - offline|) of the others
    max_dF: float  # [N] largest |F_bag - F_offline| (the contact wrench along the normal)
    static_F: tuple[float, ...]  # [N] static force error per window, from the bag
    surfaces: tuple[str, ...]  # the windows' surfaces
    summary: str  # the recorder's line


def nodes_markdown(rows: Sequence[NodeRow], wall: float) -> str:
    """Return the section on the runs through the ROS nodes (lockstep, recorded)."""
    lines = ['## Through the ROS nodes (lockstep, recorded)', '',
             'The same runs through the arm node, the outer loop node and the controller node '
             '(`mrfob_sim` arm and outer_loop, `mrfob_control` controller in the ros2_control '
             f'profile), one process each, the recorder in it; {wall:.0f} s of wall time. The '
             'bags (`bags/`) read back (`mrfob_tools.arm.nodes.read_arm_bag`) against the '
             'offline runs above: series equal bit for bit, the largest difference of the '
             'others, and the static force error computed from the bag.', '']
    head = ['controller', 'ticks', 'equal to offline', 'max abs(dF) [N]', 'others',
            *(f'{surface} static F, from the bag [N]' for surface in rows[0].surfaces)] \
        if rows else []
    table = [[r.label, str(r.ticks), f'{len(r.equal)} of {len(r.equal) + len(r.differ)}',
              _n(r.max_dF, '.2g'), ', '.join(f'{n} {_n(d, ".2g")}' for n, d in r.differ)
              or '-', *(_n(f) for f in r.static_F)] for r in rows]
    lines += _table(head, table) + ['']
    return '\n'.join(lines)


def _plain(obj):
    if dataclasses.is_dataclass(obj):
        return {f.name: _plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [_plain(x) for x in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    return obj


def as_json(metrics, model_error, guard, nodes=()) -> dict:
    """Return every number of the report as plain data."""
    return {'controllers': _plain(list(metrics)), 'model_error': _plain(list(model_error)),
            'guard': _plain(list(guard)), 'nodes': _plain(list(nodes))}
