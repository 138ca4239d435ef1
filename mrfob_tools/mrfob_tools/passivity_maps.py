"""PNG maps of the passive region over (J_r/J_m, omega_q) and Re[Z(jw)] plots (matplotlib).

``passivity map --out DIR`` writes them. One figure per sampling case (continuous, and the
sampled loop when a rate is given): a panel per port and terminations, the three the
controller's guard decides first, then the two friction-port cases (eqs. 12, 13 do not
follow from the model; docs/passivity.md). Then one Re[Z(jw)] figure per port at the chosen
point, continuous solid and sampled dashed in the same colour per case.
"""

from __future__ import annotations

from dataclasses import replace
import math
from pathlib import Path

from mrfob_control.core.passivity import (
    PORTS,
    Case,
    ControlOpen,
    EnvironmentLocked,
    FrictionFree,
    PDClosed,
    Sampling,
    SpringEndFree,
    SystemParams,
    is_passive,
    port_model,
    sampled_guard_cases,
    standard_cases,
)

__all__ = ['guard_checks', 'map_cases', 'write_maps']

PASSIVE, NOT_PASSIVE = '#1a9850', '#d73027'


def map_cases(pd: PDClosed) -> tuple[tuple[Case, bool], ...]:
    """Return the panels: (case, whether the controller's guard decides on it)."""
    return (
        (Case('environment', control=ControlOpen(), friction=FrictionFree()), True),
        (Case('environment', control=pd, friction=FrictionFree()), True),
        (Case('control', environment=EnvironmentLocked(), friction=FrictionFree()), True),
        (Case('friction', environment=SpringEndFree(), control=ControlOpen()), False),
        (Case('friction', environment=EnvironmentLocked(), control=ControlOpen()), False),
    )


def guard_checks(case: Case, decides: bool, sampling: Sampling | None) -> bool:
    """Whether the controller's guard checks ``case`` in a map (``decides``: in continuous time).

    Sampled, it checks (and only warns on) :func:`sampled_guard_cases` alone.
    """
    return decides if sampling is None else case in sampled_guard_cases()


def _legend_panel(ax, sampled: bool) -> None:
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [Patch(color=PASSIVE, label='passive'), Patch(color=NOT_PASSIVE,
                                                             label='not passive'),
               Line2D([], [], color='k', ls='--', label='J_r = J_m (Lemma 1)'),
               Line2D([], [], color='k', marker='*', ls='', ms=12, label='this setting')]
    if sampled:
        handles.append(Line2D([], [], color='b', ls=':', label='J_r omega_q T = 2 J_m'))
    ax.legend(handles=handles, loc='upper left', fontsize=10, frameon=False)
    # The guard refuses on the continuous-time rows only; the sampled case only warns.
    says = ("[guard]: the panel the controller's passivity\nguard checks sampled; it "
            'only warns where it\nis red (ros2 param set refuses where the\ncontinuous-time '
            'map is red). The other ports fail\nfor every J_r once sampled '
            '(docs/passivity.md)') if sampled else (
        "[guard]: a panel the controller's passivity\nguard decides on (ros2 param set is\n"
        'refused where it is red)')
    ax.text(0.0, 0.05, says, fontsize=9, transform=ax.transAxes, va='bottom')
    ax.axis('off')


def write_maps(out: Path, params: SystemParams, sampling: Sampling | None, pd: PDClosed,
               f_m: float, env, ratio_axis, omega_axis) -> list[Path]:
    """Write the region maps and Re[Z] plots into ``out``; return the paths written."""
    import matplotlib

    matplotlib.use('Agg')
    from matplotlib.colors import ListedColormap
    import matplotlib.pyplot as plt
    import numpy as np

    ratios = np.linspace(*ratio_axis)
    omegas = np.geomspace(*omega_axis)
    cases = map_cases(pd)
    cmap = ListedColormap([NOT_PASSIVE, PASSIVE])
    written = []
    for sm in [None] if sampling is None else [None, sampling]:
        fig, axes = plt.subplots(2, 3, figsize=(15.0, 9.0), constrained_layout=True)
        for ax, (case, decides) in zip(axes.flat, cases, strict=False):
            grid = np.zeros((len(omegas), len(ratios)))
            for i, wq in enumerate(omegas):
                for j, r in enumerate(ratios):
                    p = replace(params, J_r=r * params.J_m, omega_q=float(wq))
                    grid[i, j] = is_passive(p, case, sm)
            ax.pcolormesh(ratios, omegas / (2 * math.pi), grid, cmap=cmap, vmin=0, vmax=1,
                          shading='nearest')
            ax.set_yscale('log')
            ax.axvline(1.0, color='k', lw=1.0, ls='--')
            if sm is not None:
                ax.plot(2.0 / (omegas * sm.period), omegas / (2 * math.pi), 'b:', lw=1.5)
                ax.set_xlim(ratios[0], ratios[-1])
            ax.plot(params.J_r / params.J_m, params.omega_q / (2 * math.pi), 'k*', ms=14)
            terms = case.describe().replace('; ', '\n')
            ax.set_title(f'{"[guard] " if guard_checks(case, decides, sm) else ""}'
                         f'{case.port} port\n{terms}',
                         fontsize=10)
            ax.set_xlabel('J_r / J_m', fontsize=10)
            ax.set_ylabel('omega_q / (2 pi) [Hz]', fontsize=10)
        _legend_panel(axes.flat[-1], sm is not None)
        tag = 'continuous' if sm is None else f'{1.0 / sm.period:g}hz' + (
            '_delay' if sm.delay else '')
        where = 'continuous time' if sm is None else sm.describe()
        fig.suptitle(f'Passive region of the MR-FOB ports, {where}\nJ_m = {params.J_m:g} '
                     f'kg m^2, k = {params.k:g} N m/rad, f_r = {params.f_r:g} N m s/rad',
                     fontsize=13)
        path = out / f'passive_region_{tag}.png'
        fig.savefig(path, dpi=100)
        plt.close(fig)
        written.append(path)
    for port in PORTS:
        written.append(_re_z_figure(out, port, params, sampling, f_m, pd, env, plt, np))
    return written


def _re_z_figure(out: Path, port: str, params: SystemParams, sampling, f_m, pd, env, plt,
                 np) -> Path:
    """Re[Z(jw)] of every standard case of ``port`` at the chosen point."""
    fig, ax = plt.subplots(figsize=(10.0, 7.0), constrained_layout=True)
    case = None
    for n, case in enumerate(c for c in standard_cases(f_m, pd, env) if c.port == port):
        color = f'C{n}'
        for sm in [None] if sampling is None else [None, sampling]:
            m = port_model(params, case, sm)
            top = math.pi / sm.period if sm else 1e5
            w = np.geomspace(1e-1, top * (0.999 if sm else 1.0), 2000)
            ax.plot(w, m.frequency_response(w).real, ls='-' if sm is None else '--', lw=1.4,
                    color=color, label=('continuous: ' if sm is None else
                                        f'{sm.describe()}: ') + case.describe())
    ax.axhline(0.0, color='k', lw=0.8)
    ax.set_xscale('log')
    ax.set_yscale('symlog', linthresh=1e-6)
    ax.set_xlabel('w [rad/s]', fontsize=11)
    ax.set_ylabel(f'Re[Z(jw)] [{port_model(params, case).unit}]  (below 0: not passive)',
                  fontsize=11)
    ax.set_title(f'{port} port at J_r = {params.J_r:g} kg m^2, omega_q = '
                 f'{params.omega_q:.5g} rad/s', fontsize=12)
    ax.grid(True, which='major', alpha=0.3)
    ax.legend(fontsize=8, loc='upper center', bbox_to_anchor=(0.5, -0.1), ncol=1,
              frameon=False)
    path = out / f're_z_{port}.png'
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
