"""``identify``: outputs a params file the nodes take; bad input is one line, exit 2, no files."""

from __future__ import annotations

import dataclasses

from mrfob_control.controller_node import ControllerNode
from mrfob_sim.actuator_node import ActuatorNode
from mrfob_tools.bag import BagWriter
from mrfob_tools.identification.cli import main as identify_main
import numpy as np
from offline_runs import offline_record, write_actuator_bag
import pytest
import yaml


@pytest.fixture(scope='module')
def identified(tmp_path_factory):
    """Run identify on a bag of the offline protocol (Table I validation friction, noisy)."""
    tmp = tmp_path_factory.mktemp('identify')
    bag = write_actuator_bag(tmp / 'bag', offline_record('stribeck', 'validation'))
    out = tmp / 'out'
    assert identify_main([str(bag), '--out', str(out), '--quiet']) == 0
    return out


def test_outputs_are_written_and_the_report_names_the_choice(identified):
    """friction.yaml, report.md, identification.json and two readable figures exist."""
    names = sorted(p.name for p in identified.iterdir())
    assert names == ['friction.yaml', 'friction_velocity.png', 'identification.json',
                     'report.md', 'residuals.png']
    assert (identified / 'friction_velocity.png').stat().st_size > 30_000
    report = (identified / 'report.md').read_text()
    assert 'Stribeck, eq. (21) **(chosen)**' in report and 'cut-off [Hz]' in report
    assert not [p for p in identified.parent.iterdir() if p.name.endswith('.partial')]


def test_the_controller_and_the_simulated_actuator_take_friction_yaml_as_is(identified, ros):
    """Both nodes start from --params-file friction.yaml and hold the identified values."""
    path = identified / 'friction.yaml'
    data = yaml.safe_load(path.read_text())
    args = ['--ros-args', '--params-file', str(path)]
    ctl = ros.add(ControllerNode(context=ros.context, cli_args=args))
    for name, value in data['controller']['ros__parameters'].items():
        assert ctl.get_parameter(name).value == value, name
    assert ctl.get_parameter('J_m').value == pytest.approx(0.14, rel=0.02)
    assert ctl.core.params[0].model.f_c == pytest.approx(0.401, rel=0.02)
    act = ros.add(ActuatorNode(context=ros.context, cli_args=args))
    want = {k.removeprefix('friction.'): v for k, v in data['actuator']['ros__parameters']
            .items() if k.startswith('friction.')}
    (joint,) = act.joints
    got = dataclasses.asdict(joint.friction)
    assert {k: got[k] for k in want} == want
    assert joint.params.J_m == data['actuator']['ros__parameters']['J_m']


def _still(n=4000, T=1e-3, **changes):
    """Return a record of an actuator at rest (noise only), with optional field changes."""
    rec = offline_record('stribeck', 'validation')
    rng = np.random.default_rng(0)
    rec = dataclasses.replace(rec, t=np.arange(n) * T, theta=1e-4 * rng.standard_normal(n),
                              theta_dot=2e-3 * rng.standard_normal(n),
                              tau_m=np.zeros(n), tau_e=5e-3 * rng.standard_normal(n),
                              excluded=np.zeros(n, bool), saturated=np.zeros(n, bool))
    return dataclasses.replace(rec, **changes)


def _moving_saturated():
    rec = offline_record('stribeck', 'validation')
    saturated = np.zeros(rec.t.size, bool)
    saturated[: rec.t.size // 5] = True
    return dataclasses.replace(rec, saturated=saturated, excluded=saturated)


@pytest.mark.parametrize(('make', 'words'), [
    ('empty_dir', 'not a'),
    ('no_actuator_state', 'no mrfob_interfaces/msg/ActuatorState topic'),
    ('short', 'too short'),
    ('still', 'not enough motion'),
    ('saturated', 'saturated on 20.0 %'),
])
def test_bad_bags_give_one_line_exit_2_and_no_output(tmp_path, capsys, make, words):
    """Each bad bag: exit status 2, one 'identify: error:' line naming it, nothing written."""
    bag = tmp_path / 'bag'
    if make == 'empty_dir':
        bag.mkdir()
    elif make == 'no_actuator_state':
        with BagWriter(bag, storage='mcap') as w:
            w.add_connection('/tau_ref', 'mrfob_interfaces/msg/TorqueReference')
    elif make == 'short':
        write_actuator_bag(bag, _still(n=1500))
    elif make == 'still':
        write_actuator_bag(bag, _still())
    else:
        rec = _moving_saturated()
        write_actuator_bag(bag, rec, saturated=rec.saturated)
    out = tmp_path / 'out'
    assert identify_main([str(bag), '--out', str(out)]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if 'error' in ln]
    assert len(err) == 1 and err[0].startswith('identify: error: ') and words in err[0], err
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ['bag']


def test_impossible_arguments_exit_2(tmp_path, capsys):
    """A zero window, an unknown model or one fold: exit 2 before reading anything."""
    for args in (['--window', '0'], ['--models', 'magic'], ['--folds', '1']):
        with pytest.raises(SystemExit) as stop:  # argparse's exit, as ros2 run sees it
            identify_main([str(tmp_path / 'nothing'), *args])
        assert stop.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert err[-1].startswith('identify: error:'), err
    assert list(tmp_path.iterdir()) == []
