"""``tune``: outputs the controller and the passivity command accept, Dask = local, bad input.

Bad input is one line, exit 2, nothing written.
"""

from __future__ import annotations

import json
import math

from mrfob_control.controller_node import ControllerNode
from mrfob_tools.passivity_cli import main as passivity_main
from mrfob_tools.tuning.cli import main as tune_main
from mrfob_tools.tuning.problem import build_problem, SweepGrid
from mrfob_tools.tuning.sweep import run_sweep
import numpy as np
import pytest
from tune_inputs import write_friction
import yaml

SMALL = ['--J_r_ratio', '1.06', '2', '3', '--f_r_ratio', '0', '1.5', '3',
         '--omega_q_hz', '5', '40', '3']


@pytest.fixture(scope='module')
def tuned(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('tune')
    friction = write_friction(tmp / 'friction.yaml')
    assert tune_main(['--friction', str(friction), '--out', str(tmp / 'out'), '--quiet',
                      *SMALL]) == 0
    return tmp / 'out'


def test_outputs_and_the_choice_is_no_worse_than_the_papers(tuned):
    """controller.yaml, report, JSON, figure; the chosen objective <= the paper setting's."""
    assert sorted(p.name for p in tuned.iterdir()) == ['controller.yaml', 'pareto.png',
                                                       'report.md', 'tune.json']
    data = json.loads((tuned / 'tune.json').read_text())
    J = data['settings']['objective']
    assert J[data['chosen_row']] <= J[data['paper_row']]
    assert data['paper']['J_r'] == pytest.approx(0.154) and data['paper']['f_r'] == 0.26
    assert sum(data['settings']['kept']) == 28  # 27 of the grid (all J_r >= 1.06 J_m), paper


def test_the_controller_starts_with_controller_yaml_and_passivity_accepts_it(tuned, ros):
    """ControllerNode takes the file as is; `passivity --port environment --port control` -> 0."""
    path = tuned / 'controller.yaml'
    values = yaml.safe_load(path.read_text())['controller']['ros__parameters']
    node = ros.add(ControllerNode(context=ros.context,
                                  cli_args=['--ros-args', '--params-file', str(path)]))
    (params,) = node.core.params
    assert params.J_r == values['J_r'] and params.f_r == values['f_r']
    assert params.omega_q == values['omega_q']
    assert node.get_parameter('J_m').value == values['J_m']
    args = ['--J_m', str(values['J_m']), '--k', str(values['k']), '--J_r', str(values['J_r']),
            '--f_r', str(values['f_r']), '--omega_q', str(values['omega_q']), '--port',
            'environment', '--port', 'control']
    assert passivity_main(args) == 0
    # (With --rate_hz every setting fails the sampled PD-closed and control ports, by O(T^2)
    # and O(T): docs/passivity.md; the guard and the sweep use Lemma 1's sampled case only.)


def test_dask_sweep_equals_the_local_sweep(tmp_path):
    """50 settings in 5 chunks on a 2-worker local Dask cluster: every metric as run locally."""
    from dask.distributed import LocalCluster

    friction = write_friction(tmp_path / 'friction.yaml')
    problem = build_problem(friction, grid=SweepGrid(J_r=(1.06, 3.0, 10), f_r=(0.0, 2.0, 5),
                                                     omega_q_hz=(5.0, 60.0, 4)))
    settings = problem.settings()[0][:50]
    assert settings.shape == (50, 3)
    local = run_sweep(problem, settings, chunk=10, progress=False)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host='127.0.0.1',
                      dashboard_address=None) as cluster:
        remote = run_sweep(problem, settings, scheduler=cluster.scheduler_address, chunk=10,
                           progress=False)
    np.testing.assert_array_equal(remote, local)
    assert np.all(np.isfinite(local[:, :3])) and np.ptp(local[:, 0]) > 1e-3


@pytest.mark.parametrize(('friction_change', 'args', 'words'), [
    ({'J_m': math.nan}, [], 'controller J_m = nan'),
    ({}, ['--J_r_ratio', '0.5', '0.9', '4'], 'no setting of the sweep passes'),
    ({}, ['--J_r_ratio', '3', '1', '4'], 'J_r range 3 .. 1'),
    ({}, ['--omega_q_hz', '5', '2000', '3'], 'Nyquist'),
    ({}, ['--rate_hz', '3000'], 'not an integer multiple'),
    ({}, ['--environment', 'mud'], 'cannot read the environment file'),
])
def test_bad_input_gives_one_line_exit_2_and_no_output(tmp_path, capsys, friction_change,
                                                        args, words):
    """NaN in friction.yaml, impossible sweeps, bad rate or environment: exit 2, one line."""
    friction = write_friction(tmp_path / 'friction.yaml', **friction_change)
    out = tmp_path / 'out'
    assert tune_main(['--friction', str(friction), '--out', str(out), '--quiet', *SMALL,
                      *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('tune: error: ') and words in err[0], err
    assert sorted(p.name for p in tmp_path.iterdir()) == ['friction.yaml']
