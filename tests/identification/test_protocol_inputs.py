"""experiment --protocol identification: a bad params file is one line, exit 2, no output."""

from __future__ import annotations

from mrfob_tools.experiment import main as experiment_main
from mrfob_tools.identification.errors import IdentificationError
from mrfob_tools.identification.protocol import load_actuator_params
import pytest


@pytest.mark.parametrize(('text', 'words'), [
    ('actuator:\n  ros__parameters:\n    friction.f_c: .nan\n', 'friction.f_c = NaN'),
    ('actuator:\n  ros__parameters:\n    J_m: -0.1\n', 'J_m = -0.1 must be > 0'),
    ('actuator:\n  ros__parameters:\n    friction_model: magic\n', "'magic' is not one of"),
    ('actuator:\n  ros__parameters:\n    bristles: 3\n', "no parameter 'bristles'"),
    ('actuator:\n  ros__parameters:\n    friction_model: lugre\n', 'LuGre needs sigma_0'),
    ('controller:\n  ros__parameters:\n    J_r: 0.2\n', 'no "actuator: ros__parameters:"'),
    ('actuator: [1, 2\n', 'cannot read a params file'),
])
def test_bad_actuator_params_are_refused_naming_the_value(tmp_path, text, words):
    """Each bad file raises IdentificationError whose one-line text names the problem."""
    path = tmp_path / 'actuator.yaml'
    path.write_text(text)
    with pytest.raises(IdentificationError, match=words) as info:
        load_actuator_params(path)
    assert '\n' not in str(info.value)


def test_a_good_file_is_read_with_its_types(tmp_path):
    """Integers for doubles become floats; the model and the preset pass as strings."""
    path = tmp_path / 'actuator.yaml'
    path.write_text('actuator:\n  ros__parameters:\n    J_m: 1\n    friction_model: lugre\n'
                    '    friction_preset: simulation\n    friction.sigma_0: 150\n')
    assert load_actuator_params(path) == {'J_m': 1.0, 'friction_model': 'lugre',
                                          'friction_preset': 'simulation',
                                          'friction.sigma_0': 150.0}


def test_the_command_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys):
    """A NaN in the params file: exit status 2, one error line, no output folder."""
    path = tmp_path / 'actuator.yaml'
    path.write_text('actuator:\n  ros__parameters:\n    friction.f_s: .nan\n')
    out = tmp_path / 'run'
    assert experiment_main(['--protocol', 'identification', '--actuator-params', str(path),
                            '--out', str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('experiment: error: ') and 'NaN' in err[0]
    assert not out.exists() and list(tmp_path.iterdir()) == [path]
    assert experiment_main(['--protocol', 'identification', '--rate_hz', '-5',
                            '--out', str(out)]) == 2
    assert 'rate-hz' in capsys.readouterr().err and not out.exists()
