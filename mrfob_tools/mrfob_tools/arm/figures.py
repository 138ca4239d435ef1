"""Figures of the arm report (matplotlib, Agg backend): PNG files, nothing on screen.

- :func:`plot_joint_torques`: tau_ref and tau_s of every joint (rows) under every controller
  (columns), Fig. 7 style, and the same grid for the error tau_ref - tau_s;
- :func:`plot_force`: F_d and F at the end effector, one panel per controller, and a zoom on
  one step and one stretch of sine with all controllers overlaid;
- :func:`plot_pose`: the arm at the contact pose, the surface and the pushing force, in 3-D and
  from the side;
- :func:`plot_passivity`: the guard question's energies per joint.

A red dashed line marks the soft-to-stiff switch, as in the paper's Fig. 7.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402  (backend must be chosen first)
import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from mrfob_sim.core.arm import ARM_JOINTS, ArmParams, load_arm_model  # noqa: E402

__all__ = ['plot_force', 'plot_joint_torques', 'plot_passivity', 'plot_pose']

_REF = {'color': 'black', 'lw': 0.8, 'ls': '--'}
_COLORS = ('tab:blue', 'tab:orange', 'tab:purple', 'tab:green', 'tab:red', 'tab:brown')


def _style(ax) -> None:
    ax.grid(True, lw=0.3, alpha=0.6)
    ax.tick_params(labelsize=7)


def _switches(ax, protocol) -> None:
    for _, t0, _ in protocol.windows()[1:]:
        ax.axvline(t0, color='red', ls='--', lw=0.8)


def _save(fig, path: Path | str) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130, bbox_inches='tight')
    plt.close(fig)
    return path


def _surface_titles(fig, axes_row, protocol) -> None:
    for ax in axes_row:
        for name, t0, t1 in protocol.windows():
            s = protocol.surface(name)
            ax.text((t0 + t1) / 2, 1.02, f'{name}: k_e = {s.k_e:g} N/m', fontsize=6,
                    ha='center', va='bottom', transform=ax.get_xaxis_transform())


def plot_joint_torques(protocol, runs: Sequence, path: Path | str, error: bool = False
                       ) -> Path:
    """Grid joints x controllers: tau_ref (dashed) and tau_s, or tau_ref - tau_s if ``error``."""
    n_j, n_c = len(ARM_JOINTS), len(runs)
    fig, axes = plt.subplots(n_j, n_c, figsize=(2.9 * n_c, 1.35 * n_j + 0.8), sharex=True,
                             sharey='row', squeeze=False)
    for c, run in enumerate(runs):
        for j in range(n_j):
            ax = axes[j, c]
            if error:
                ax.plot(run.t, run.tau_ref[:, j] - run.tau_s[:, j], color=_COLORS[j], lw=0.6)
                ax.axhline(0.0, color='black', lw=0.4)
            else:
                ax.plot(run.t, run.tau_s[:, j], color=_COLORS[j], lw=0.8, label=r'$\tau_s$')
                ax.plot(run.t, run.tau_ref[:, j], **_REF, label=r'$\tau_{ref}$')
            _switches(ax, protocol)
            _style(ax)
            if c == 0:
                what = r'$\tau_{ref}-\tau_s$' if error else r'$\tau$'
                ax.set_ylabel(f'{ARM_JOINTS[j]}\n{what} [N m]', fontsize=7)
        axes[0, c].set_title(run.label, fontsize=8, pad=12)
        axes[-1, c].set_xlabel('t [s]', fontsize=7)
    if error:
        # Errors are small next to the steps' transients: clip the view to show the static part.
        for j in range(n_j):
            spread = np.nanpercentile(np.abs(np.concatenate(
                [r.tau_ref[:, j] - r.tau_s[:, j] for r in runs])), 98)
            axes[j, 0].set_ylim(-1.3 * spread, 1.3 * spread)
    else:
        axes[0, 0].legend(fontsize=6, loc='lower left')
    _surface_titles(fig, axes[0], protocol)
    title = ('Joint torque error per joint (view clipped at the 98th percentile: step '
             'transients leave it)' if error else 'Joint torque tracking per joint')
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


def plot_force(protocol, runs: Sequence, path: Path | str, zoom_path: Path | str) -> Path:
    """End-effector force: F_d (dashed) and F per controller; a zoom figure overlays all."""
    n = len(runs)
    fig, axes = plt.subplots(n, 1, figsize=(8.0, 1.5 * n + 0.6), sharex=True, sharey=True,
                             squeeze=False)
    for i, run in enumerate(runs):
        ax = axes[i, 0]
        ax.plot(run.t, run.F, color='tab:blue', lw=0.8, label='F')
        ax.plot(run.t, run.f_d, **_REF, label=r'$F_d$')
        _switches(ax, protocol)
        _style(ax)
        ax.set_ylabel('F [N]', fontsize=7)
        ax.set_title(run.label, fontsize=8, loc='left')
    axes[0, 0].legend(fontsize=6, loc='upper right', ncol=2)
    axes[-1, 0].set_xlabel('t [s]', fontsize=7)
    _surface_titles(fig, axes[0], protocol)
    fig.suptitle('End-effector force on the surface', fontsize=9)
    fig.tight_layout()
    _save(fig, path)
    # Zoom: the stiff window's up-step and a stretch of each sine, every controller overlaid.
    stiff = [w for w in protocol.windows() if w[0] == 'stiff']
    t_step = (stiff[0][1] if stiff else 0.0) + protocol.step_duration
    sine0 = protocol.windows()[0][1] + len(protocol.step_levels) * protocol.step_duration
    spans = [('step up, stiff surface', t_step - 0.05, t_step + 0.45),
             ('the same step settling (zoom)', t_step + 0.5, t_step + protocol.step_duration
              - 0.01),
             ('sine, soft surface', sine0, sine0 + 2.0)]
    fig, axes = plt.subplots(1, len(spans), figsize=(11.0, 3.0), squeeze=False)
    for k, (name, t0, t1) in enumerate(spans):
        ax = axes[0, k]
        for i, run in enumerate(runs):
            m = (run.t >= t0) & (run.t <= t1)
            ax.plot(run.t[m], run.F[m], lw=0.9, color=f'C{i}', label=run.label)
        m = (runs[0].t >= t0) & (runs[0].t <= t1)
        ax.plot(runs[0].t[m], runs[0].f_d[m], **_REF, label=r'$F_d$')
        ax.set_title(name, fontsize=8)
        ax.set_xlabel('t [s]', fontsize=7)
        _style(ax)
        if k == 1:
            level = float(np.median(runs[0].f_d[m]))
            dev = min(max(float(np.nanmax(np.abs(r.F[m] - level))) for r in runs), 1.5)
            ax.set_ylim(level - 1.2 * dev, level + 1.2 * dev)
    axes[0, 0].set_ylabel('F [N]', fontsize=7)
    axes[0, -1].legend(fontsize=6, loc='upper left', bbox_to_anchor=(1.02, 1.0))
    fig.tight_layout()
    return _save(fig, zoom_path)


def _chain(params: ArmParams):
    """Return the points to draw at the contact pose: joint origins, tool tip, surface."""
    model, idx = load_arm_model(params)
    d = mujoco.MjData(model)
    d.qpos[idx.lnk] = params.contact_pose
    d.qpos[idx.rot] = params.contact_pose
    mujoco.mj_kinematics(model, d)
    points = np.vstack([[0.0, 0.0, 0.0]] + [d.xpos[b] for b in idx.links]
                       + [d.site_xpos[idx.ee]])
    axes = np.array([d.xaxis[model.body_jntadr[b]] for b in idx.links])
    surface = d.site_xpos[idx.surface].copy(), d.site_xmat[idx.surface].reshape(3, 3).copy()
    return points, axes, surface


def plot_pose(params: ArmParams, force: float, path: Path | str) -> Path:
    """Draw the arm at the contact pose pushing with ``force`` [N]: 3-D, side and front views."""
    points, joint_axes, (p_s, R_s) = _chain(params)
    n = R_s[:, 2]
    fig = plt.figure(figsize=(13.0, 4.6))
    ax3 = fig.add_subplot(1, 3, 1, projection='3d')
    side = fig.add_subplot(1, 3, 2)
    front = fig.add_subplot(1, 3, 3)
    u, v = np.meshgrid(np.linspace(-0.15, 0.15, 2), np.linspace(-0.15, 0.15, 2))
    plane = p_s[:, None, None] + R_s[:, 0, None, None] * u + R_s[:, 1, None, None] * v
    ax3.plot_surface(plane[0], plane[1], plane[2], color='tan', alpha=0.35)
    ax3.plot(points[:, 0], points[:, 1], points[:, 2], '-o', color='0.3', lw=3, ms=4)
    for k, (p, a) in enumerate(zip(points[1:7], joint_axes, strict=True)):
        ax3.quiver(*p, *(0.06 * a), color=_COLORS[k], lw=1.5)
        ax3.text(*(p + 0.02), ARM_JOINTS[k], fontsize=6)
    tip = points[-1]
    scale = 0.012  # m per N
    ax3.quiver(*(tip + force * scale * n), *(-force * scale * n), color='red', lw=2)
    ax3.text(*(tip + force * scale * n), f'F = {force:g} N', color='red', fontsize=7)
    ax3.set_xlabel('x [m]', fontsize=7)
    ax3.set_ylabel('y [m]', fontsize=7)
    ax3.set_box_aspect((np.ptp(points[:, 0]) + 0.3, np.ptp(points[:, 1]) + 0.3,
                        np.ptp(points[:, 2]) + 0.1))
    ax3.tick_params(labelsize=6)
    ax3.view_init(elev=22, azim=-60)
    ax3.set_title('contact pose, z up [m] (joint axes coloured)', fontsize=8)
    # Side view (x-z) and front view (y-z, along x: the surface's tilt is in this plane).
    corners = np.array([p_s + a * R_s[:, 0] + b * R_s[:, 1]
                        for a, b in ((-0.15, -0.15), (0.15, -0.15), (0.15, 0.15), (-0.15, 0.15))])
    tilt = np.degrees(params.surface_tilt)
    for ax, (i, j), name in ((side, (0, 2), 'side view (x-z)'),
                             (front, (1, 2), f'front view (y-z): surface tilted {tilt:g} deg, '
                                             'F along its normal')):
        ax.fill(corners[:, i], corners[:, j], color='tan', alpha=0.5)
        ax.plot(points[:, i], points[:, j], '-o', color='0.3', lw=3, ms=4)
        for k, p in enumerate(points[1:7]):
            ax.annotate(ARM_JOINTS[k], (p[i], p[j]), fontsize=6, xytext=(4, 4),
                        textcoords='offset points')
        ax.annotate('', xy=(tip[i], tip[j]),
                    xytext=(tip[i] + force * scale * n[i], tip[j] + force * scale * n[j]),
                    arrowprops={'arrowstyle': '->', 'color': 'red', 'lw': 1.5})
        ax.set_aspect('equal')
        ax.set_xlabel('xyz'[i] + ' [m]', fontsize=7)
        ax.set_ylabel('z [m]', fontsize=7)
        ax.set_title(name, fontsize=7)
        _style(ax)
    fig.tight_layout()
    return _save(fig, path)


def plot_passivity(protocol, runs: Sequence, path: Path | str) -> Path:
    """Per run (column): eps_frc per joint [J] above, the surface force below."""
    n = len(runs)
    fig, axes = plt.subplots(2, n, figsize=(3.2 * n, 4.6), sharex=True, squeeze=False)
    for c, run in enumerate(runs):
        for j in range(len(ARM_JOINTS)):
            axes[0, c].plot(run.t, run.eps_frc[:, j], color=_COLORS[j], lw=0.8,
                            label=ARM_JOINTS[j])
        axes[0, c].axhline(0.0, color='black', lw=0.5)
        axes[0, c].set_title(run.label, fontsize=7)
        axes[1, c].plot(run.t, run.F, color='tab:blue', lw=0.7, label='F')
        axes[1, c].plot(run.t, run.f_d, **_REF, label=r'$F_d$')
        axes[1, c].set_xlabel('t [s]', fontsize=7)
        for a in axes[:, c]:
            _style(a)
    axes[0, 0].set_ylabel(r'$\epsilon_{frc} = E_{frc} - E_{MR-FOB}$ [J]', fontsize=7)
    axes[1, 0].set_ylabel('F [N]', fontsize=7)
    axes[0, 0].legend(fontsize=5, ncol=2)
    axes[1, 0].legend(fontsize=6)
    fig.tight_layout()
    return _save(fig, path)
