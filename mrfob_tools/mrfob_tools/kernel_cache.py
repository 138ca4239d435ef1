"""Compile the numba kernels into numba's on-disk cache once, before anything needs them.

    scripts/in_env python -m mrfob_tools.kernel_cache

The kernels (``@njit(cache=True)``) compile on their first call, and ``scripts/setup.sh``
clears their cache whenever a package source changed (a caller's cached machine code does not
follow a change of its callee). Left to the first call, every process that starts before the
cache is written compiles the same kernels again: a node comes up ~2-3 s later, and each
worker of the test suite and each node process it starts pays it in the suite's first
minute. ``make setup`` runs this after clearing the cache instead: a few steps of each path
whose argument types the kernels are compiled for (the offline runner in both couplings, the
four nodes in lockstep, the arm), every Fig. 7 controller and every arm controller.
"""

from __future__ import annotations

import dataclasses
import sys
import time

__all__ = ['compile_kernels', 'main']


def compile_kernels(log=print) -> None:
    """Run the kernel paths briefly (see the module docstring)."""
    from mrfob_tools.arm.protocol import ArmProtocol, default_controllers
    from mrfob_tools.arm.runner import run_arm
    from mrfob_tools.offline.runner import simulate
    from mrfob_tools.offline.scenario import load_scenario
    from mrfob_tools.stack import run_stack

    t0 = time.monotonic()
    scenario = load_scenario('fig7')
    for coupling in ('split_extrapolate', 'monolithic'):
        plant = dataclasses.replace(scenario.plant, duration=0.002, coupling=coupling)
        for spec in scenario.controllers:
            simulate(plant, spec.params, scenario.reference)
    log(f'kernel cache: offline runner ({time.monotonic() - t0:.0f} s)')
    t1 = time.monotonic()
    for spec in scenario.controllers:
        run_stack(scenario, spec, timing='lockstep', duration=0.002, collect=False,
                  timeout=120.0)
    log(f'kernel cache: nodes ({time.monotonic() - t1:.0f} s)')
    t2 = time.monotonic()
    protocol = ArmProtocol()
    for controller in default_controllers(protocol.arm):
        run_arm(protocol, controller, duration=0.002)
    log(f'kernel cache: arm ({time.monotonic() - t2:.0f} s)')


def main() -> int:
    """Compile; 0, or 1 with the error in one line (the kernels then compile on first use)."""
    from mrfob_tools.ros_domains import use_own_domain

    claim = use_own_domain()  # the nodes' few steps, seen by no other run here
    try:
        compile_kernels()
    except Exception as exc:  # noqa: BLE001 (a warning: nothing is lost, only time)
        print(f'kernel cache: not compiled ({type(exc).__name__}: {exc}); the kernels '
              'compile on first use', file=sys.stderr)
        return 1
    finally:
        claim.release()
    return 0


if __name__ == '__main__':
    sys.exit(main())
