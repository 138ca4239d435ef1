"""Paper-style PNG figures (matplotlib, Agg backend) for Figs. 4, 5 and 7, and step close-ups.

Each function takes :class:`~mrfob_tools.offline.runner.OfflineResult` objects and a path and
writes one PNG; nothing is shown on screen.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402  (backend must be chosen first)

__all__ = ['plot_fig4', 'plot_fig5', 'plot_fig7', 'plot_steps']

_REF = {'color': 'black', 'lw': 1.0, 'ls': '--', 'label': r'$\tau_{ref}$'}
_OUT = {'color': 'tab:blue', 'lw': 1.0, 'label': r'$\tau_e$'}


def _style(ax) -> None:
    ax.grid(True, lw=0.3, alpha=0.6)
    ax.tick_params(labelsize=8)


def _save(fig, path: Path | str) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return path


def plot_fig4(result, path: Path | str, title: str = '') -> Path:
    """Fig. 4 panel: tau_ref and tau_e [N m] above, eps_frc = E_frc - E_MR-FOB [J] below."""
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(6.0, 4.0), sharex=True)
    a1.plot(result.t, result.tau_e, **_OUT)
    a1.plot(result.t, result.tau_ref, **{**_REF, 'lw': 0.6})
    a1.set_ylabel('torque [N m]', fontsize=8)
    a1.legend(fontsize=7, loc='upper left', ncol=2)
    a2.plot(result.t, result.eps_frc, color='tab:red', lw=1.0)
    a2.axhline(0.0, color='black', lw=0.5)
    a2.set_ylabel(r'$\epsilon_{frc}$ [J]', fontsize=8)
    a2.set_xlabel('t [s]', fontsize=8)
    for a in (a1, a2):
        _style(a)
    a1.set_title(title or result.label, fontsize=9)
    return _save(fig, path)


def plot_fig5(results: Sequence, path: Path | str, title: str = '') -> Path:
    """Fig. 5: one column per controller; tau_ref/tau_e, tau_err, tau_frc vs its estimate.

    Each column is titled with its run's label, unless there is one run and a ``title``.
    """
    n = len(results)
    fig, axes = plt.subplots(3, n, figsize=(4.0 * n, 5.5), sharex=True, squeeze=False)
    for j, r in enumerate(results):
        a1, a2, a3 = axes[:, j]
        a1.plot(r.t, r.tau_e, **_OUT)
        a1.plot(r.t, r.tau_ref, **_REF)
        if n > 1 or not title:  # one run under a title: the title names it
            a1.set_title(r.label, fontsize=9)
        a2.plot(r.t, r.tau_err, color='tab:green', lw=1.0)
        a3.plot(r.t, r.tau_frc, color='tab:red', lw=1.0, label=r'$\tau_{frc}$')
        if any(abs(v) > 0.0 for v in r.tau_frc_hat[:: max(1, r.t.size // 200)]):
            a3.plot(r.t, r.tau_frc_hat, color='tab:blue', lw=0.8, ls='--',
                    label=r'$\hat\tau_{frc}$')
        a3.legend(fontsize=7, loc='upper right')
        a3.set_xlabel('t [s]', fontsize=8)
        if j == 0:
            a1.set_ylabel('torque [N m]', fontsize=8)
            a2.set_ylabel(r'$\tau_{err}$ [N m]', fontsize=8)
            a3.set_ylabel('friction [N m]', fontsize=8)
        a1.legend(fontsize=7, loc='upper right')
        for a in (a1, a2, a3):
            _style(a)
    if title:
        fig.suptitle(title, fontsize=10)
    return _save(fig, path)


def _label_switches(ax, times: Sequence[float], labels: Sequence[str], fontsize: float = 7.0,
                    gap: float = 6.0) -> int:
    """Write ``labels[i]`` above the axes at its line x = ``times[i]``; return the rows used.

    A label starts at its line (ends there when it would leave the axes on the right) and goes
    in the lowest row where it stays ``gap`` [points] clear of every label already in that row,
    so that none overlaps another however close the change points are (text extents measured
    with the figure's renderer; a wider axes later only moves the lines further apart). A
    dotted leader continues the line up to its label, behind the other labels (which have a
    white background), so that each label reads against its own line. Rows are
    ``fontsize + 3`` points apart.
    """
    fig = ax.figure
    renderer = fig.canvas.get_renderer()
    right = ax.get_window_extent(renderer).x1
    pad = gap * fig.dpi / 72.0
    rows: list[list[tuple[float, float]]] = []  # occupied [x0, x1] per row [display units]
    style = {'xycoords': ('data', 'axes fraction'), 'textcoords': 'offset points',
             'va': 'bottom', 'annotation_clip': False}
    for t, label in sorted(zip(times, labels, strict=False)):
        if not label:
            continue
        for row in range(len(rows) + 1):
            y = 2.0 + row * (fontsize + 3.0)
            text = None
            for ha in ('left', 'right'):
                if text is not None:
                    text.remove()
                text = ax.annotate(label, xy=(t, 1.0), xytext=(0.0, y), ha=ha,
                                   fontsize=fontsize, color='darkred', zorder=4,
                                   bbox={'boxstyle': 'square,pad=0.15', 'fc': 'white',
                                         'ec': 'none'}, **style)
                box = text.get_window_extent(renderer)
                if box.x1 <= right:
                    break
            taken = rows[row] if row < len(rows) else []
            if all(box.x1 + pad <= x0 or box.x0 >= x1 + pad for x0, x1 in taken):
                if row == len(rows):
                    rows.append([])
                rows[row].append((box.x0, box.x1))
                if row:
                    ax.annotate('', xy=(t, 1.0), xytext=(0.0, y), zorder=3, **style,
                                arrowprops={'arrowstyle': '-', 'color': 'red', 'lw': 0.6,
                                            'ls': ':', 'shrinkA': 0, 'shrinkB': 0})
                break
            text.remove()
    return len(rows)


def plot_fig7(results: Sequence, path: Path | str, switch_times: Sequence[float] = (),
              env_labels: Sequence[str] = (), title: str = '',
              switch_labels: Sequence[str] = ()) -> Path:
    """Fig. 7: one row per controller, tau_ref and tau_e [N m]; red dashed environment switch.

    ``env_labels`` name the spans between the switches (the paper's "soft" / "stiff");
    ``switch_labels`` say what changed at each switch time, written at its line, in as many
    rows as keep them from overlapping. Rows are titled "(a) label", ... unless there is one
    run and a ``title``.
    """
    n = len(results)
    fig, axes = plt.subplots(n, 1, figsize=(7.0, 1.9 * n), sharex=True, squeeze=False)
    for i, r in enumerate(results):
        a = axes[i, 0]
        a.plot(r.t, r.tau_e, **_OUT)
        a.plot(r.t, r.tau_ref, **_REF)
        for ts in switch_times:
            a.axvline(ts, color='red', ls='--', lw=1.0)
        a.set_ylabel('torque [N m]', fontsize=8)
        panel = f'({chr(97 + i)}) {r.label}' if n > 1 or not title else ''
        a.set_title(panel, fontsize=9, loc='left')
        _style(a)
        if i == 0:
            a.legend(fontsize=7, loc='upper right', ncol=2)
            edges = [r.t[0], *switch_times, r.t[-1]]
            for label, t0, t1 in zip(env_labels, edges[:-1], edges[1:], strict=False):
                a.text(0.5 * (t0 + t1), 1.02, label, transform=a.get_xaxis_transform(),
                       ha='center', va='bottom', fontsize=7)
            if switch_labels:
                a.set_xlim(*a.get_xlim())  # fixed now: the labels are placed in data x
                rows = _label_switches(a, switch_times, switch_labels)
                # The row's title goes above the label rows, the figure grows by them.
                a.set_title(panel, fontsize=9, loc='left', pad=6.0 + 10.0 * rows)
                fig.set_figheight(1.9 * n + 0.14 * rows)
    axes[-1, 0].set_xlabel('t [s]', fontsize=8)
    if title:
        fig.suptitle(title, fontsize=10)
    return _save(fig, path)


_FORM_COLORS = ('tab:blue', 'tab:orange', 'tab:green', 'tab:red')


def plot_steps(results: dict, path: Path | str, windows: Sequence[tuple[float, float, str]],
               title: str = '') -> Path:
    """Close-ups of steps: one column per window (t0, t1 [s], name), runs overlaid.

    ``results`` maps a legend label to a run; top row tau_ref and each run's tau_e [N m],
    bottom row each run's tau_m [N m] on a symmetric-log axis (linear within +-1 N m), so that
    a derivative kick of tens of N m and the torque between steps show on one axis.
    """
    n = len(windows)
    fig, axes = plt.subplots(2, n, figsize=(3.6 * n, 4.2), squeeze=False, sharex='col')
    for j, (t0, t1, name) in enumerate(windows):
        top, bottom = axes[0, j], axes[1, j]
        ref_drawn = False
        for (label, r), color in zip(results.items(), _FORM_COLORS, strict=False):
            w = (r.t >= t0) & (r.t <= t1)
            if not ref_drawn:
                top.plot(r.t[w], r.tau_ref[w], **_REF)
                ref_drawn = True
            top.plot(r.t[w], r.tau_e[w], color=color, lw=1.0, label=rf'$\tau_e$, {label}')
            bottom.plot(r.t[w], r.tau_m[w], color=color, lw=1.0, label=label)
        bottom.set_yscale('symlog', linthresh=1.0)
        top.set_title(name, fontsize=9, loc='left')
        top.set_ylabel('torque [N m]', fontsize=8)
        bottom.set_ylabel(r'$\tau_m$ [N m]', fontsize=8)
        bottom.set_xlabel('t [s]', fontsize=8)
        for a in (top, bottom):
            _style(a)
    axes[0, 0].legend(fontsize=7, loc='best')
    if title:
        fig.suptitle(title, fontsize=10)
    return _save(fig, path)
