"""The Fig. 7 loop sampled slower than 2 kHz, offline: where full gains break, and scaled ones.

A controller starved of CPU samples and holds every dt instead of every 0.5 ms. This runs the
offline runner (:func:`mrfob_tools.offline.runner.simulate`, the nodes' split coupling) with
the controller period set to dt and a one-sample computation delay (the transport and hold of
a real loop), once with the paper's gains and once with P, D and omega_q scaled by
:func:`mrfob_control.core.compensation.gain_scale` (``gain_scale_interval`` 2 ms, what the
controller node does in real time). Prints max |tau_e| in the stiff segment and the RMSE of
tau_ref - tau_e per segment; "unstable" where max |tau_e| exceeds 100 N m (the reference stays
below 1 N m). Never asserts.

    scripts/in_env python benchmarks/sampled_rate.py [--interval 0.002]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

import numpy as np

from mrfob_control.core.compensation import gain_scale
from mrfob_tools.offline.runner import simulate
from mrfob_tools.offline.scenario import load_scenario

DTS = (5e-4, 2e-3, 4e-3, 6e-3, 8e-3, 1e-2, 2e-2, 4e-2)  # controller periods [s]


def _cell(result, t) -> str:
    stiff = t >= 15.0
    peak = float(np.max(np.abs(result.tau_e[stiff])))
    if not peak < 100.0:
        return 'unstable'
    rmse = [float(np.sqrt(np.mean(result.tau_err[m][1:] ** 2))) for m in (~stiff, stiff)]
    return f'{peak:.2f} ({rmse[0]:.3f} / {rmse[1]:.3f})'


def main() -> int:
    """Print the table."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--interval', type=float, default=0.002,
                   help='gain_scale_interval [s] (default 0.002)')
    args = p.parse_args()
    scenario = load_scenario('fig7')
    print(f'Fig. 7, one-sample delay; max |tau_e| stiff [N m] (RMSE soft / stiff [N m]); '
          f'scaled: gain_scale_interval {args.interval * 1e3:g} ms')
    print('| controller | dt [ms] | rate [Hz] | full gains | scaled (s) |')
    print('|---|---|---|---|---|')
    with np.errstate(all='ignore'):
        for spec in scenario.controllers:
            for dt in DTS:
                plant = dataclasses.replace(scenario.plant, controller_period=dt, delay=True,
                                            coupling='split_extrapolate')
                s = gain_scale(dt, args.interval)
                # The study runs the unstable ones too (the offline runner refuses them).
                full = simulate(plant, spec.params, scenario.reference, allow_unstable=True)
                scaled = simulate(plant, spec.params.with_gains_scaled(s), scenario.reference,
                                  allow_unstable=True)
                print(f'| {spec.label} | {dt * 1e3:g} | {1 / dt:g} | {_cell(full, plant.t)} | '
                      f'{_cell(scaled, plant.t)} ({s:.3g}) |')
    return 0


if __name__ == '__main__':
    sys.exit(main())
