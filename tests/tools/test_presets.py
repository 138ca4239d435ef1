"""The committed presets and docs/parameters.md are exactly what `presets` writes from the sources.

The presets hold the node parameters of their scenario (the mapping lockstep runs use) and the
reference lists every parameter of every node schema; both are generated, so a change to a
scenario, a schema or a default that is not re-generated fails here.
"""

from __future__ import annotations

import functools
from pathlib import Path

import pytest
import yaml

from mrfob_tools.offline.scenario import load_scenario
from mrfob_tools.presets import generated_paths, main, preset_parameters, PRESETS, render
from mrfob_tools.stack import node_parameters

ROOT = Path(__file__).resolve().parents[2]


_rendered = functools.cache(render)  # once per test process, at the first test that needs it


def test_generated_paths_are_what_render_writes():
    """The test ids below come from generated_paths, without rendering: the same files."""
    assert generated_paths() == list(_rendered())


@pytest.mark.parametrize('rel', sorted(generated_paths()))
def test_committed_file_equals_generated(rel):
    """Each generated file is committed exactly as `ros2 run mrfob_tools presets` writes it."""
    assert (ROOT / rel).read_text(encoding='utf-8') == _rendered()[rel], \
        f'{rel} is stale: run `ros2 run mrfob_tools presets`'


@pytest.mark.parametrize('preset', sorted(n for n, p in PRESETS.items() if p.source == 'scenario'))
def test_preset_values_are_their_runs(preset):
    """Parsed back, a preset holds its runs' node parameters but the per-run ones.

    One joint: plain names; N joints: each joint's run under <joint>.<name>.
    """
    expected = preset_parameters(preset)
    joints = PRESETS[preset].joints
    for package, nodes in (('mrfob_sim', ('actuator', 'environment')),
                           ('mrfob_control', ('controller', 'reference'))):
        data = yaml.safe_load((ROOT / package / 'config' / f'{preset}.yaml').read_text())
        for node in nodes:
            want = {k: v for k, v in expected[node].items()
                    if k not in {'timing', 'duration', 'use_sim_time'}
                    and not k.endswith('tau_max')}
            assert data[node]['ros__parameters'] == want, (package, node)
            if joints:
                assert data[node]['ros__parameters']['joints'] == list(joints)


def test_one_joint_presets_are_the_scenario_runs():
    """preset_parameters of a one-joint preset is node_parameters of its scenario run."""
    sc = load_scenario('fig7')
    assert preset_parameters('validation') == node_parameters(sc, sc.controllers[3],
                                                              timing='realtime')


def test_check_names_a_stale_file(tmp_path, capsys):
    """--check on a tree with one edited preset exits 1 naming that file, writing nothing."""
    for rel, text in _rendered().items():
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text(text)
    stale = tmp_path / 'mrfob_control' / 'config' / 'validation.yaml'
    stale.write_text(stale.read_text().replace('J_r: 0.154', 'J_r: 0.2'))
    assert main(['--root', str(tmp_path), '--check']) == 1
    err = capsys.readouterr().err
    assert err.strip() == ('presets: error: out of date: mrfob_control/config/validation.yaml '
                           '(run: ros2 run mrfob_tools presets)')
    assert 'J_r: 0.2' in stale.read_text()
    assert main(['--root', str(tmp_path)]) == 0
    assert main(['--root', str(tmp_path), '--check']) == 0


def test_arm_preset_values_are_the_arm_experiments():
    """Parsed back, the arm preset holds the arm experiment's node parameters but per-run ones.

    The torque limits stay: they are the arm's motors' 30 N m, not the nodes' defaults.
    """
    from mrfob_tools.arm.nodes import arm_node_parameters
    from mrfob_tools.arm.protocol import ArmProtocol, default_controllers

    ((_, index),) = PRESETS['arm'].runs
    protocol = ArmProtocol()
    expected = arm_node_parameters(protocol, default_controllers(protocol.arm)[index],
                                   timing='realtime')
    for package, nodes in (('mrfob_sim', ('arm', 'outer_loop')),
                           ('mrfob_control', ('controller',))):
        data = yaml.safe_load((ROOT / package / 'config' / 'arm.yaml').read_text())
        assert set(data) == set(nodes), package
        for node in nodes:
            want = {k: v for k, v in expected[node].items() if k not in {'timing', 'duration'}}
            assert data[node]['ros__parameters'] == want, (package, node)
    assert data['controller']['ros__parameters']['joint2.tau_max'] == 30.0
