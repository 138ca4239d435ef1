"""The helpers every mrfob_tools command shares (mrfob_tools.cli)."""

from __future__ import annotations

from mrfob_tools.cli import CommandParser, report_error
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
