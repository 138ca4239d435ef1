"""The ``passivity`` command: table, exit statuses, one-line errors, presets and maps."""

from __future__ import annotations

import os
from pathlib import Path
import subprocess
import sys

import pytest

from mrfob_tools.passivity_cli import main

ROOT = Path(__file__).resolve().parents[2]
BASE = ['--J_m', '0.14', '--k', '58', '--f_r', '0', '--omega_q', '628.3185307179586']


def run(capsys, argv):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_passive_ports_exit_zero_and_table(capsys):
    """J_r = 1.1 J_m with environment and control ports deciding: exit 0, a row per case."""
    code, out, err = run(capsys, [*BASE, '--J_r', '0.154', '--port', 'environment',
                                  '--port', 'control'])
    assert code == 0 and err == ''
    assert 'control port open (nu = 0); no friction (tau_frc = 0)' in out
    assert 'environment locked (q_dot = 0)' in out
    assert 'J_r >= 0.14 kg m^2' in out  # margin column
    assert 'result: PASSIVE' in out


def test_default_is_the_controllers_guard(capsys):
    """Default: the guard's rows (environment, control; continuous) decide, exit 0 at 1.1 J_m."""
    code, out, _ = run(capsys, [*BASE, '--J_r', '0.154'])
    assert code == 0
    assert 'result: PASSIVE: the controller accepts this setting' in out
    assert not [ln for ln in out.splitlines() if ln.startswith('friction')]
    code, out, _ = run(capsys, [*BASE, '--J_r', '0.126'])
    assert code == 1
    assert 'result: NOT PASSIVE: the controller refuses this setting' in out
    assert '(Lemma 1, eq. 3)' in out


def test_guard_with_rate_judges_the_sampled_loop(capsys):
    """--rate_hz 2000: a line per loop; 3400 rad/s warns (a tick of delay), 1e6 is refused."""
    code, out, _ = run(capsys, [*BASE, '--J_r', '0.154', '--omega_q', '125.66', '--rate_hz',
                                '2000', '--no-margin'])
    assert code == 0 and 'result: PASSIVE: the controller accepts this setting' in out
    assert '  no delay: refused if unstable (lockstep, offline, real time): sampled loop stable ' \
           'at 2000 Hz, no delay' in out
    assert '[exact: stable for omega_q < 3636.33 rad/s]' in out
    assert '[exact: stable for omega_q < 3284.46 rad/s]' in out  # one tick, applied torque
    code, out, _ = run(capsys, [*BASE, '--J_r', '0.154', '--omega_q', '3400', '--rate_hz',
                                '2000', '--no-margin'])  # unstable only with a tick of delay
    assert code == 0 and 'sampled loop unstable at 2000 Hz, one-tick delay' in out
    code, out, _ = run(capsys, [*BASE, '--J_r', '0.154', '--omega_q', '1e6', '--rate_hz',
                                '2000', '--no-margin'])
    assert code == 1 and 'pole at z = -549' in out
    assert 'result: UNSTABLE: the controller refuses this setting: sampled loop unstable at ' \
           '2000 Hz, no delay: pole at z = -549' in out


def test_all_ports_exit_one_because_friction_port_locked(capsys):
    """--port all: the locked friction port is not passive for any J_r, so exit 1."""
    code, out, _ = run(capsys, [*BASE, '--J_r', '0.154', '--no-margin', '--port', 'all'])
    assert code == 1
    assert 'friction port [environment locked (q_dot = 0); control port open (nu = 0)]' in out
    assert "net friction theta' -> tau_frc - tau_frc_hat: passive" in out
    code, _, _ = run(capsys, [*BASE, '--J_r', '0.154', '--no-margin', '--port', 'friction'])
    assert code == 1


def test_net_friction_port_follows_lemma_4(capsys):
    """--port net_friction with viscous f_m: passive iff f_m >= (J_m - J_r) omega_q."""
    bound = (0.14 - 0.126) * 628.3185307179586  # 8.796 N m s/rad
    code, out, _ = run(capsys, [*BASE, '--J_r', '0.126', '--port', 'net_friction',
                                '--f_m', f'{bound * 1.01}'])
    assert code == 0, out
    code, out, _ = run(capsys, [*BASE, '--J_r', '0.126', '--port', 'net_friction',
                                '--f_m', f'{bound * 0.99}'])
    assert code == 1 and 'NOT passive' in out


def test_underestimated_jr_exit_one_with_lemma(capsys):
    """J_r = 0.9 J_m: the environment port fails, the reason names Lemma 1, exit 1."""
    code, out, _ = run(capsys, [*BASE, '--J_r', '0.126', '--port', 'environment',
                                '--no-margin'])
    assert code == 1
    assert 'J_r = 0.126 kg m^2 < J_m = 0.14 kg m^2 (Lemma 1, eq. 3)' in out


def test_sampled_rows_with_rate(capsys):
    """--rate_hz 2000 adds sampled rows; the environment port (control open) stays passive."""
    code, out, _ = run(capsys, [*BASE, '--J_r', '0.154', '--rate_hz', '2000', '--no-margin',
                                '--port', 'environment'])
    lines = [ln for ln in out.splitlines() if 'sampled T = 0.0005 s (2000 Hz)' in ln]
    assert len(lines) >= 5
    env_open = [ln for ln in lines if ln.startswith('environment')
                and 'control port open' in ln]
    assert env_open and 'passive' in env_open[0] and 'NOT' not in env_open[0]
    assert code == 1  # the PD-closed environment row is not passive when sampled


@pytest.mark.parametrize(('argv', 'text'), [
    ([*BASE, '--J_r', '0.154', '--J_m', '-0.14'], 'J_m = -0.14 must be > 0'),
    ([*BASE, '--J_r', '0.154', '--omega_q', '0'], 'omega_q = 0.0 must be > 0'),
    ([*BASE, '--J_r', 'nan'], 'J_r = nan must be finite'),
    ([*BASE, '--J_r', '0.154', '--rate_hz', '0'], 'rate_hz = 0.0 must be finite and > 0'),
    ([*BASE, '--J_r', '0.154', '--f_m', '-1'], 'f_m = -1.0 must be finite and >= 0'),
    (['--k', '58'], 'missing --J_m, --J_r, --omega_q'),
    ([*BASE, '--J_r', '0.154', '--port', 'foo'], "invalid choice: 'foo'"),
    ([*BASE, '--J_r', 'abc'], "invalid float value: 'abc'"),
    (['--preset', 'nonexistent'], "preset 'nonexistent' not found"),
    (['map', *BASE, '--J_r', '0.154'], 'the following arguments are required: --out'),
])
def test_bad_arguments_one_line_exit_two(capsys, argv, text):
    """Bad arguments: exit status 2 and exactly one line on stderr, no traceback."""
    code, out, err = run(capsys, argv)
    assert code == 2
    assert err.count('\n') == 1 and err.startswith('passivity: error: ')
    assert text in err and 'Traceback' not in err
    assert out == ''


def test_presets_from_table_one(capsys):
    """Both presets load; validation runs the 2 kHz loop and Lemma 4 rows with f_m = 0.26."""
    code, out, _ = run(capsys, ['--preset', 'validation', '--no-margin'])
    assert code == 0  # the controller's guard accepts Table I's validation setting
    assert 'omega_q = 125.664 rad/s (20 Hz)' in out and 'T = 0.0005 s' in out
    assert 'f_m = 0.26 N m s/rad' in out
    code, out, _ = run(capsys, ['--preset', 'simulation', '--no-margin', '--port',
                                'environment', '--J_r', '0.126'])
    assert code == 1 and 'omega_q = 628.319 rad/s (100 Hz)' in out


def test_help_states_omega_q_unit(capsys):
    """--help exits 0 and says omega_q is in rad/s, not Hz."""
    code, out, _ = run(capsys, ['--help'])
    assert code == 0
    assert 'omega_q in rad/s, NOT Hz' in ' '.join(out.split())


def test_map_writes_pngs(capsys, tmp_path):
    """'passivity map' writes the continuous and 2 kHz region maps and a Re[Z] plot per port."""
    code, out, _ = run(capsys, ['map', '--out', str(tmp_path), *BASE, '--J_r', '0.154',
                                '--rate_hz', '2000', '--resolution', '5', '4'])
    assert code == 0
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ['passive_region_2000hz.png', 'passive_region_continuous.png',
                     're_z_control.png', 're_z_environment.png', 're_z_friction.png']
    for p in tmp_path.iterdir():
        assert p.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
        assert str(p) in out


def test_subprocess_module_entry(tmp_path):
    """Run as a module in a subprocess: NaN gives exit 2 and one stderr line, a pass exit 0."""
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(str(ROOT / p) for p in
                                        ('mrfob_sim', 'mrfob_control', 'mrfob_tools'))
    cmd = [sys.executable, '-m', 'mrfob_tools.passivity_cli', *BASE]
    bad = subprocess.run([*cmd, '--J_r', 'nan'], capture_output=True, text=True, env=env,
                         timeout=60, check=False)
    assert bad.returncode == 2
    assert bad.stderr.strip().splitlines() == ['passivity: error: J_r = nan must be finite']
    ok = subprocess.run([*cmd, '--J_r', '0.154', '--port', 'environment', '--no-margin'],
                        capture_output=True, text=True, env=env, timeout=60, check=False)
    assert ok.returncode == 0 and 'result: PASSIVE' in ok.stdout


def test_map_panels_tag_what_the_guard_checks():
    """The maps tag [guard] on exactly the cases the controller's guard checks.

    Continuous time: the three it decides on; sampled: the one it checks there (the PD-closed
    and control-port panels are red for every J_r once sampled).
    """
    from mrfob_control.core.passivity import PDClosed, Sampling, guard
    from mrfob_tools.passivity_maps import guard_checks, map_cases

    cases = map_cases(PDClosed())  # Table I gains, as the guard's default
    continuous = [(c.port, c.describe()) for c, d in cases if guard_checks(c, d, None)]
    sampled = [(c.port, c.describe()) for c, d in cases if guard_checks(c, d, Sampling(5e-4))]
    report = guard(0.14, 58.0, 0.154, 0.0, 125.66, sample_period=5e-4)
    assert continuous == [(v.port, v.terminations) for v in report.continuous.verdicts]
    assert sampled == [(v.port, v.terminations) for v in report.sampled.verdicts]
    assert len(continuous) == 3 and len(sampled) == 1
