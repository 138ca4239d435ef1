"""Security basics: no user string reaches a shell; file paths from the command line are checked.

- Static: no ``shell=True``, ``os.system``, ``os.popen`` (or a command given as one string) in
  the packages, the ros2 stand-in, the benchmarks or the scripts (AST scan, not a grep, so a
  comment does not count and an alias does not hide).
- Dynamic: a hostile ``-o`` of the recorder (``$(touch ...)``, backticks, ``;``) creates a
  literal directory and runs nothing; ``--overwrite`` refuses a symlink and a directory that
  is not a bag; ``analyze --out`` with a hostile name writes a literal folder.
- No node takes a file path as a ROS parameter: every string parameter is a checked choice.
"""

from __future__ import annotations

import ast
from pathlib import Path
import subprocess

from fault_helpers import ros2
from mrfob_tools.bag import BagWriter, write_run_bag
from mrfob_tools.processes import start_group
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
SCANNED = ['mrfob_sim/mrfob_sim', 'mrfob_control/mrfob_control', 'mrfob_tools/mrfob_tools',
           'devtools/ros2_pip/ros2_pip', 'benchmarks', 'scripts', 'tests']
_SUBPROCESS = {'run', 'Popen', 'call', 'check_call', 'check_output', 'getoutput',
               'getstatusoutput'}


def _shell_uses(path: Path) -> list[str]:
    found = []
    tree = ast.parse(path.read_text(encoding='utf-8'), str(path))
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        f = node.func
        name = f.attr if isinstance(f, ast.Attribute) else getattr(f, 'id', '')
        owner = f.value.id if isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name) \
            else ''
        where = f'{path.relative_to(ROOT)}:{node.lineno}'
        if any(k.arg == 'shell' and not (isinstance(k.value, ast.Constant)
                                         and k.value.value is False) for k in node.keywords):
            found.append(f'{where}: shell= argument')
        if owner == 'os' and name in ('system', 'popen') or name in ('getoutput',
                                                                    'getstatusoutput'):
            found.append(f'{where}: {owner}.{name}')
        if owner == 'subprocess' and name in _SUBPROCESS and node.args and isinstance(
                node.args[0], (ast.JoinedStr, ast.BinOp)) or (
                owner == 'subprocess' and node.args and isinstance(node.args[0], ast.Constant)
                and isinstance(node.args[0].value, str)):
            found.append(f'{where}: command given as one string')
    return found


def test_no_user_string_can_reach_a_shell():
    """No shell=True, os.system, os.popen or one-string command in any scanned Python file."""
    files = [p for d in SCANNED for p in (ROOT / d).rglob('*.py')
             if 'build' not in p.parts and '__pycache__' not in p.parts]
    found = [hit for p in files for hit in _shell_uses(p)]
    print(f'\nshell scan: {len(files)} Python files, {len(found)} shell uses')
    assert len(files) > 50
    assert not found, found
    # The scan itself finds what it looks for.
    probe = ROOT / 'tests' / 'faults' / '_shell_probe.py'
    try:
        probe.write_text('import os, subprocess\nos.system("x")\nsubprocess.run("ls", '
                         'shell=True)\nsubprocess.call(f"ls {1}")\n')
        assert len(_shell_uses(probe)) == 4
    finally:
        probe.unlink()


def _record(out, cwd, *extra):
    return start_group([ros2(), 'run', 'mrfob_tools', 'record', '-o', out, *extra], cwd=cwd,
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_hostile_output_paths_are_literal_directories(tmp_path):
    """`-o '$(touch M)'`, backticks and `;` create literal bag directories; no M appears."""
    hostile = {'subst': '$(touch pwned_subst)', 'backtick': '`touch pwned_tick`',
               'chain': 'bag; touch pwned_chain', 'abs': f'$(touch {tmp_path}/pwned_abs)'}
    procs = {k: _record(v, tmp_path, '--duration', '0.3') for k, v in hostile.items()}
    for key, proc in procs.items():
        out, err = proc.communicate(timeout=120)
        assert proc.returncode == 0, (key, err[-2000:])
    # What a shell would have created: none of it exists.
    for marker in ('pwned_subst', 'pwned_tick', 'pwned_chain', 'pwned_abs'):
        assert not (tmp_path / marker).exists(), marker
    # What was asked for, literally: a closed bag directory of exactly that name.
    for key, value in hostile.items():
        bag = tmp_path / value  # an absolute part inside the name stays a relative path
        if value.startswith('$(touch /'):
            bag = tmp_path.joinpath('$(touch ', *Path(value[len('$(touch '):]).parts[1:])
        assert (bag / 'metadata.yaml').is_file(), (key, sorted(tmp_path.rglob('*')))


def test_overwrite_refuses_symlinks_and_non_bag_directories(tmp_path):
    """--overwrite on a symlink, non-bag folder or under a file: exit 1, all kept."""
    real = tmp_path / 'real'
    with BagWriter(real):
        pass
    link = tmp_path / 'link'
    link.symlink_to(real)
    other = tmp_path / 'documents'
    other.mkdir()
    (other / 'thesis.tex').write_text('precious\n')
    under_file = tmp_path / 'afile'
    under_file.write_text('x\n')
    cases = {'symlink': str(link), 'not a bag': str(other),
             'parent is a file': str(under_file / 'bag')}
    procs = {k: _record(v, tmp_path, '--overwrite', '--duration', '0.2')
             for k, v in cases.items()}
    for key, proc in procs.items():
        _, err = proc.communicate(timeout=120)
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert proc.returncode == 1, (key, err[-2000:])
        assert len(lines) == 1 and lines[0].startswith('record: error: '), (key, err)
    assert sorted(p.name for p in real.iterdir()) == ['metadata.yaml', 'real_0.mcap']
    assert (other / 'thesis.tex').read_text() == 'precious\n'
    assert link.is_symlink()


def test_analyze_out_with_a_hostile_name_is_a_literal_folder(tmp_path):
    """`analyze --out '$(touch M)'` writes its files into a folder of that literal name."""
    t = np.arange(400) * 5e-4
    write_run_bag(tmp_path / 'bag', t, {'tau_ref': np.ones_like(t)})
    name = '$(touch pwned_analyze); `id`'
    proc = subprocess.run([ros2(), 'run', 'mrfob_tools', 'analyze', str(tmp_path / 'bag'),
                           '--out', name, '--quiet', '--no-figures'], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert (tmp_path / name / 'metrics.json').is_file()
    assert not (tmp_path / 'pwned_analyze').exists()


@pytest.mark.parametrize('factory', ['actuator', 'environment', 'controller', 'reference'])
def test_no_node_takes_a_free_form_string_parameter(factory):
    """Every string parameter of every node is a choice it validates (no path, no command)."""
    import rclpy
    from rclpy.parameter import Parameter
    classes = {'actuator': ('mrfob_sim.actuator_node', 'ActuatorNode'),
               'environment': ('mrfob_sim.environment_node', 'EnvironmentNode'),
               'controller': ('mrfob_control.controller_node', 'ControllerNode'),
               'reference': ('mrfob_control.reference_node', 'ReferenceNode')}
    module, cls = classes[factory]
    import importlib
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = getattr(importlib.import_module(module), cls)(context=context)
        strings = [n for n in node._parameters
                   if node.describe_parameter(n).type == 4]  # PARAMETER_STRING
        assert strings
        for n in strings:
            d = node.describe_parameter(n)
            # A choice, cpu_affinity (a CPU list parsed into integers, hostile text below), or
            # a read-only name ruled by a pattern (a topic, a JointState entry).
            assert d.additional_constraints.startswith(('one of: ', 'CPU list: ')) or (
                d.read_only and d.additional_constraints.startswith(('a topic name: ',
                                                                     'a JointState entry'))), n
            if not d.read_only:
                r = node.set_parameters([Parameter(n, value='/etc/passwd')])[0]
                assert not r.successful and n in r.reason
        node.destroy_node()
        with pytest.raises(ValueError, match='cpu_affinity = .* is not a CPU list'):
            getattr(importlib.import_module(module), cls)(
                context=context, parameter_overrides=[
                    Parameter('cpu_affinity', value='$(touch /tmp/mrfob_pwned)')])
    finally:
        rclpy.try_shutdown(context=context)
