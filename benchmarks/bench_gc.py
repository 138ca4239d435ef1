"""How long a full garbage-collector pass stops a composed real-time process, frozen or not.

    scripts/in_env python benchmarks/bench_gc.py [--seconds 20] [--repeats 3] [--unfrozen]

Runs ``compose`` (the validation preset's four nodes and the recorder, real time, 2 kHz) in
this process, as ``bringup`` does. Once the run is steady (after half of ``--seconds``) a
timer thread forces full collections (``gc.collect()``, which holds the GIL: every callback of
the process waits for it) ``--repeats`` times each way, alternated: with the start-up objects
frozen, as :func:`mrfob_control.ros.runner.spin_nodes` leaves them, and unfrozen, as a
process that does not freeze them would scan them. Prints the objects frozen and the passes'
durations [ms]; the gen-2 passes the collector ran by itself are listed with their time since
start. ``--unfrozen`` undoes the freeze 2 s after the start instead and forces nothing: the
collector's own passes over a whole run of a process that does not freeze (e.g. ``--seconds
600`` for how often it comes). A ROS domain of its own, localhost discovery. Never asserts.
"""

from __future__ import annotations

import argparse
import gc
import os
from pathlib import Path
import signal
import sys
import tempfile
import threading
import time


def main(argv=None) -> int:
    """Run and print."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--seconds', type=float, default=20.0)
    p.add_argument('--repeats', type=int, default=3)
    p.add_argument('--unfrozen', action='store_true',
                   help='unfreeze after 2 s and only time what the collector does itself')
    args = p.parse_args(argv)

    from mrfob_tools.ros_domains import use_own_domain

    claim = use_own_domain()
    t0 = time.perf_counter()
    own, forced = [], {'frozen': [], 'unfrozen': []}
    state = {'start': 0.0, 'forcing': False}

    def on_gc(phase, info):
        if info['generation'] != 2 or state['forcing']:
            return
        if phase == 'start':
            state['start'] = time.perf_counter()
        else:
            own.append((state['start'] - t0, (time.perf_counter() - state['start']) * 1e3))

    def unfreeze():
        time.sleep(2.0)
        state['frozen'] = gc.get_freeze_count()
        gc.unfreeze()
        time.sleep(max(0.0, args.seconds - (time.perf_counter() - t0)))
        os.kill(os.getpid(), signal.SIGINT)

    def force():
        time.sleep(args.seconds / 2)
        state['forcing'] = True
        frozen = gc.get_freeze_count()
        for _ in range(args.repeats):
            for way in ('frozen', 'unfrozen'):
                if way == 'unfrozen':
                    gc.unfreeze()
                start = time.perf_counter()
                gc.collect()
                forced[way].append((time.perf_counter() - start) * 1e3)
                if way == 'unfrozen':
                    gc.freeze()
                time.sleep(0.5)
        state['forcing'] = False
        state['frozen'] = frozen
        time.sleep(max(0.0, args.seconds - (time.perf_counter() - t0)))
        os.kill(os.getpid(), signal.SIGINT)

    gc.callbacks.append(on_gc)
    threading.Thread(target=unfreeze if args.unfrozen else force, daemon=True).start()
    from mrfob_tools import compose
    from mrfob_tools.presets import installed_config

    params = [a for pkg in ('mrfob_control', 'mrfob_sim')
              for a in ('--params-file', str(installed_config(pkg) / 'validation.yaml'))]
    with tempfile.TemporaryDirectory() as tmp:
        status = compose.main(['controller', 'reference', 'environment', 'actuator',
                               '--record', str(Path(tmp) / 'bag'), '--ros-args', *params])
    claim.release()
    print(f'\nobjects frozen at the steady state: {state.get("frozen", 0)}'
          + (' (unfrozen after 2 s)' if args.unfrozen else ''))
    for way, ms in forced.items():
        if ms:
            print(f'forced full pass, {way:8s}: ' + ', '.join(f'{d:.1f}' for d in ms) + ' ms')
    print('gen-2 passes of the collector itself (t [s], ms): '
          + (', '.join(f'{t:.1f} s {d:.1f}' for t, d in own) or 'none'))
    return status or 0


if __name__ == '__main__':
    sys.exit(main())
