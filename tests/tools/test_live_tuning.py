"""The live-tuning demo cannot report success after a failed step (real processes, bringup's)."""

from __future__ import annotations

from pathlib import Path
import shutil

import pytest
import yaml

pytest.importorskip('rclpy', reason='the demo runs ROS nodes (run: make test)')
from mrfob_tools import live_tuning  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.serial]  # real-time runs with ros2 param set
ROOT = Path(__file__).resolve().parents[2]


def test_a_set_that_does_not_do_what_it_shows_fails_the_demo(tmp_path, monkeypatch):
    """J_r 0.2 is accepted and in the bag; J_r 0.1 (refused) claimed as accepted -> failure."""
    monkeypatch.setattr(live_tuning, 'CHANGES', ((1.0, 'J_r', '0.2', True),
                                                 (2.0, 'J_r', '0.1', True)))
    path, failures = live_tuning.run_demo(tmp_path / 'demo', duration=4.0, log=lambda _m: None)
    assert len(failures) == 1, failures
    assert failures[0].startswith('ros2 param set /controller J_r 0.1: expected "Set parameter '
                                  'successful", got: Setting parameter failed: passivity')
    report = path.read_text()
    assert 'controller.J_r := 0.2' in report  # the accepted one is a change point of the bag
    assert '- FAILED: ros2 param set /controller J_r 0.1' in report
    assert 'every step did what it shows' not in report


def test_a_node_that_does_not_start_fails_the_demo_and_main_exits_one(tmp_path, monkeypatch,
                                                                        capsys):
    """A controller that refuses its parameters file: no step runs, exit status 1."""
    share = tmp_path / 'share'
    for pkg in ('mrfob_sim', 'mrfob_control'):
        (share / pkg).mkdir(parents=True)
        shutil.copy(ROOT / pkg / 'config' / 'validation.yaml', share / pkg)
    ctl = share / 'mrfob_control' / 'validation.yaml'
    data = yaml.safe_load(ctl.read_text())
    data['controller']['ros__parameters']['J_r'] = -1.0
    ctl.write_text(yaml.safe_dump(data))
    from mrfob_tools import bringup

    monkeypatch.setattr(bringup, 'installed_config', lambda pkg: share / pkg)
    code = live_tuning.main(['--out', str(tmp_path / 'demo'), '--processes', 'each'])
    err = capsys.readouterr().err
    assert code == 1
    assert 'live_tuning: ' in err and 'controller exited on its own (status 2)' in err
    report = (tmp_path / 'demo' / 'report.md').read_text()
    assert '$ ros2 param set' not in report and '- FAILED: controller exited' in report
    assert 'J_r' in report  # the controller's one-line reason is among its last lines
