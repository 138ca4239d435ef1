"""Identification protocols recorded once per test run, for every test file that needs one.

tests/identification/test_identification_runs.py identifies from them and
tests/tuning/test_close_loop.py tunes from one; under pytest-xdist the two files run in
different worker processes. The first that asks for a recording makes it, holding a lock in
the folder the workers share (the session's base temporary folder's parent); the others wait
for it and read it.
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path
import shutil

import yaml

# The compressed protocol at 1 kHz (noisy sensors, the defaults): what both files identify.
ARGS = ('--protocol', 'identification', '--compressed', '--rate_hz', '1000')
# The actuator of the recording named 'second' (a friction set not in Table I): both files
# use it, and a recording is made once per name, so it is written here once.
SECOND = {'J_m': 0.09, 'friction_model': 'stribeck', 'friction.f_c': 0.25,
          'friction.f_s': 0.35, 'friction.v_s': 0.03, 'friction.f_m': 0.08}


def identification_recording(tmp_path_factory, name: str,
                             actuator_params: dict | None) -> Path:
    """Return the run folder (``bag/``, ``protocol.yaml``) of the protocol on that actuator.

    ``name`` names the recording: one name, one actuator (``actuator_params`` over Table I's
    validation set; None: the set itself).
    """
    from mrfob_tools.experiment import main as experiment_main

    root = tmp_path_factory.getbasetemp()
    if os.environ.get('PYTEST_XDIST_WORKER'):
        root = root.parent  # shared by the workers of this run
    folder = root / f'identification_{name}'
    with open(root / f'identification_{name}.lock', 'w') as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        if not (folder / 'done').exists():
            shutil.rmtree(folder, ignore_errors=True)  # a recording that did not finish
            folder.mkdir()
            args = [*ARGS, '--out', str(folder / 'run')]
            if actuator_params is not None:
                path = folder / 'actuator.yaml'
                path.write_text(yaml.safe_dump({'actuator': {'ros__parameters':
                                                             actuator_params}}))
                args += ['--actuator-params', str(path)]
            assert experiment_main(args) == 0
            (folder / 'done').touch()
    return folder / 'run'
