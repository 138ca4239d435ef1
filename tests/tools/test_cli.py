"""The helpers every mrfob_tools command shares (mrfob_tools.cli)."""

from __future__ import annotations

import json
import math
from pathlib import Path

from mrfob_tools.cli import CommandParser, format_number, report_error, to_json
import numpy as np
import pytest


def _parser(**kwargs) -> CommandParser:
    p = CommandParser(prog='tool', **kwargs)
    p.add_argument('--rate', type=float, default=2000.0, help='rate [Hz]')
    p.add_argument('--gain', type=float, default=5.0, help='gain (default 5, Table I)')
    p.add_argument('--out', default=None, help='output folder')
    p.add_argument('--fast', action='store_true', help='skip the slow part')
    p.add_argument('--no-plot', dest='plot', action='store_false', help='no figures')
    return p


def test_parser_error_is_one_line_with_exit_status_2(capsys):
    """A bad value gives exactly '<prog>: error: <message>' on stderr and SystemExit(2)."""
    with pytest.raises(SystemExit) as exc:
        _parser().parse_args(['--rate', 'abc'])
    assert exc.value.code == 2
    out, err = capsys.readouterr()
    assert out == '' and err == "tool: error: argument --rate: invalid float value: 'abc'\n"


def test_error_prog_names_the_command_of_a_subcommand(capsys):
    """error_prog replaces prog in the error line, the usage line keeps prog."""
    p = _parser(error_prog='passivity')
    assert p.format_usage().startswith('usage: tool ')
    with pytest.raises(SystemExit):
        p.parse_args(['--bogus'])
    assert capsys.readouterr().err == 'passivity: error: unrecognized arguments: --bogus\n'


def test_help_shows_only_true_defaults_not_yet_written():
    """Help adds '(default: 2000.0)' to --rate only: not to None, flags or hand-written ones."""
    text = ' '.join(_parser().format_help().split())
    assert 'rate [Hz] (default: 2000.0)' in text
    assert 'gain (default 5, Table I)' in text and 'Table I) (default' not in text
    assert '(default: None)' not in text and '(default: True)' not in text
    assert '(default: False)' not in text


def test_report_error_prints_one_line_and_returns_the_status(capsys):
    """report_error prints '<prog>: error: <message>' on stderr and hands back the status."""
    assert report_error('analyze', ValueError('no bag'), 1) == 1
    assert capsys.readouterr().err == 'analyze: error: no bag\n'


@pytest.mark.parametrize(('value', 'spec', 'missing', 'text'), [
    (0.123456, '.4g', '-', '0.1235'),
    (np.float64(2.5), '.3f', '-', '2.500'),
    (np.float32(0.25), '.2f', '-', '0.25'),
    (7, '.4g', '-', '7'),
    (None, '.4g', '-', '-'),
    (math.nan, '.4g', '-', '-'),
    (-math.inf, '.4g', '-', '-'),
    ('3/4', '.4f', '-', '3/4'),
    (True, '.4g', '-', 'True'),
    (math.nan, '.6g', None, 'nan'),
    (None, '.6g', None, 'None'),
    ([1.0, 2.0], '.6g', None, '[1.0, 2.0]'),
])
def test_format_number(value, spec, missing, text):
    """Numbers take the call site's format; None/NaN/inf give `missing`; others are str()."""
    assert format_number(value, spec, missing=missing) == text


def test_to_json_writes_numpy_as_numbers_and_non_finite_as_null():
    """Passes if numpy values become numbers and lists, NaN and inf null, and a path its text."""
    data = {'a': np.float64(1.5), 'b': np.int64(3), 'c': math.nan, 'd': [math.inf, 2.0],
            'e': (np.float64(-math.inf),), 'f': np.array([1.0, np.nan]), 'g': Path('/x/y'),
            'h': np.bool_(True)}
    text = to_json(data)
    assert 'NaN' not in text and 'Infinity' not in text
    assert json.loads(text) == {'a': 1.5, 'b': 3, 'c': None, 'd': [None, 2.0], 'e': [None],
                                'f': [1.0, None], 'g': '/x/y', 'h': True}
    assert to_json([1], indent=None) == '[1]'


def test_experiment_offers_the_derivative_forms_of_the_pd():
    """Passes if experiment's written-out choices are mrfob_control.core.pd.DERIVATIVE_ON."""
    from mrfob_control.core.pd import DERIVATIVE_ON
    from mrfob_tools import experiment

    assert experiment.DERIVATIVE_ON == DERIVATIVE_ON
