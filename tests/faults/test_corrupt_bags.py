"""Corrupt and wrong inputs to `ros2 run mrfob_tools analyze`: one line, non-zero, no output.

Each case runs the installed command as a separate process (all cases started at once, to
keep the wall time low). A bad input must give exit status 1, exactly one line on stderr
starting with ``analyze: error:`` (no traceback), and leave no output folder (nor a
temporary one) behind. The in-process cases of tests/tools/test_analyze_bag.py are not
repeated; this adds the end-to-end path and the inputs below.
"""

from __future__ import annotations

import shutil
import subprocess

from fault_helpers import ros2
from mrfob_tools.bag import BagWriter, mrfob_typestore, write_run_bag
from mrfob_tools.processes import start_group
import numpy as np
import pytest

T = 5e-4  # s


def _good(path):
    t = np.arange(2000) * T
    write_run_bag(path, t, {'tau_ref': np.ones_like(t), 'tau_e': 0.9 * np.ones_like(t),
                            'mode': 'mrfob', 'j_r': 0.154, 'omega_q': 125.0},
                  ground_truth={'e_frc': 0.1 * t}, environment={'k_e': 100.0})
    return path


def _copy(src, dst, drop=(), truncate=None, empty=()):
    shutil.copytree(src, dst)
    for name in drop:
        for f in dst.glob(name):
            f.unlink()
    for name in empty:
        for f in dst.glob(name):
            f.write_bytes(b'')
    if truncate is not None:
        f = next(dst.glob('*.mcap'))
        with f.open('r+b') as fh:
            fh.truncate(int(f.stat().st_size * truncate))
    return dst


def _other_topics(path):
    store = mrfob_typestore()
    cls = store.types['std_msgs/msg/String']
    with BagWriter(path) as w:
        c = w.add_connection('/chatter', 'std_msgs/msg/String')
        for i in range(10):
            w.write(c, i, store.serialize_cdr(cls(data=f'hello {i}'), 'std_msgs/msg/String'))
    return path


def _mrfob_without_controller_state(path):
    t = np.arange(100) * T
    write_run_bag(path, t, {'tau_ref': np.ones_like(t)})
    bag2 = path.with_name(path.name + '_src')
    shutil.move(path, bag2)
    from mrfob_tools.bag import open_bag, read_raw
    src = open_bag(bag2)
    raw = read_raw(src, ['/tau_ref'])['/tau_ref'] if '/tau_ref' in src.topics else None
    with BagWriter(path) as w:
        c = w.add_connection('/actuator_state', 'mrfob_interfaces/msg/ActuatorState')
        store = mrfob_typestore()
        msg = store.types['mrfob_interfaces/msg/ActuatorState']
        for i in range(10):
            m = msg(header=store.types['std_msgs/msg/Header'](
                stamp=store.types['builtin_interfaces/msg/Time'](sec=0, nanosec=i), frame_id=''),
                theta=0.0, theta_dot=0.0, tau_e=0.0, tau_m=0.0, command_timeout=False,
                saturated=False, environment_lost=False, loop_latency=float('nan'))
            w.write(c, i, store.serialize_cdr(m, 'mrfob_interfaces/msg/ActuatorState'))
    shutil.rmtree(bag2)
    del raw
    return path


def _garbage_payload(path):
    with BagWriter(path) as w:
        c = w.add_connection('/controller_state', 'mrfob_interfaces/msg/ControllerState')
        rng = np.random.default_rng(7)
        for i in range(20):
            w.write(c, i, b'\x00\x01\x00\x00' + rng.bytes(int(rng.integers(1, 40))))
    return path


def _bad_yaml(src, dst):
    _copy(src, dst)
    (dst / 'metadata.yaml').write_text('rosbag2_bagfile_information: [unclosed\n  : : :\n')
    return dst


def _wrong_yaml(src, dst):
    _copy(src, dst)
    (dst / 'metadata.yaml').write_text('rosbag2_bagfile_information:\n  version: 9\n')
    return dst


def _text_mcap_no_meta(dst):
    dst.mkdir()
    (dst / 'x_0.mcap').write_text('this is not an mcap file\n')
    return dst


def _parent_of_bag(src, dst):
    dst.mkdir()
    shutil.copytree(src, dst / 'inner')
    return dst


CASES = {
    # name: (builder(tmp, good) -> path given to analyze, word the error line must contain)
    'truncated, metadata present': (lambda d, g: _copy(g, d / 'b', truncate=0.5),
                                    'truncated or damaged'),
    'truncated to the header, no metadata': (
        lambda d, g: _copy(g, d / 'b', drop=['metadata.yaml'], truncate=0.001),
        'no complete message'),
    'zero-byte file': (lambda d, g: (d / 'b.mcap').write_bytes(b'') or d / 'b.mcap', 'empty'),
    'zero-byte storage file': (lambda d, g: _copy(g, d / 'b', empty=['*.mcap']), 'empty'),
    'zero-byte metadata.yaml': (lambda d, g: _copy(g, d / 'b', empty=['metadata.yaml']),
                                'empty'),
    'zero-byte storage, no metadata': (
        lambda d, g: _copy(g, d / 'b', drop=['metadata.yaml'], empty=['*.mcap']), 'empty'),
    'metadata.yaml and storage missing': (
        lambda d, g: _copy(g, d / 'b', drop=['metadata.yaml', '*.mcap']), 'not a bag'),
    'storage file missing, metadata present': (lambda d, g: _copy(g, d / 'b', drop=['*.mcap']),
                                               'cannot read bag'),
    'metadata.yaml not YAML': (lambda d, g: _bad_yaml(g, d / 'b'), 'cannot read bag'),
    'metadata.yaml without its fields': (lambda d, g: _wrong_yaml(g, d / 'b'),
                                         'cannot read bag'),
    'text file named .mcap, no metadata': (lambda d, g: _text_mcap_no_meta(d / 'b'),
                                           'not an MCAP file'),
    'wrong directory (empty)': (lambda d, g: (d / 'b').mkdir() or d / 'b', 'not a bag'),
    'wrong directory (the parent of a bag)': (lambda d, g: _parent_of_bag(g, d / 'b'),
                                              'not a bag'),
    'wrong directory (does not exist)': (lambda d, g: d / 'missing', 'no such bag'),
    'a bag of other topics': (lambda d, g: _other_topics(d / 'b'), 'no mrfob topics'),
    'mrfob topics without controller_state': (
        lambda d, g: _mrfob_without_controller_state(d / 'b'), 'no controller_state'),
    'controller_state with garbage payload': (lambda d, g: _garbage_payload(d / 'b'),
                                              'controller_state'),
}


@pytest.fixture(scope='module')
def results(tmp_path_factory):
    """Run `ros2 run mrfob_tools analyze` on every case at once; collect (path, out, result)."""
    base = tmp_path_factory.mktemp('corrupt')
    good = _good(base / 'good')
    procs = {}
    for i, (name, (build, _)) in enumerate(CASES.items()):
        case = base / f'case{i}'
        case.mkdir()
        bag = build(case, good)
        out = case / 'analysis'
        procs[name] = (bag, out, start_group(
            [ros2(), 'run', 'mrfob_tools', 'analyze', str(bag), '--out', str(out), '--quiet'],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True))
    done = {}
    for name, (bag, out, proc) in procs.items():
        stdout, stderr = proc.communicate(timeout=180)
        done[name] = (bag, out, proc.returncode, stdout, stderr)
    print(f'\ncorrupt bags: {len(done)} inputs, '
          f'{sum(r[2] == 1 for r in done.values())} refused with exit status 1')
    return done


@pytest.mark.parametrize('name', list(CASES))
def test_corrupt_input_gives_one_line_exit_1_and_writes_nothing(results, name):
    """Exit status 1, one `analyze: error:` line naming the problem, no (partial) output."""
    bag, out, rc, stdout, stderr = results[name]
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    assert rc == 1, (rc, stderr[-2000:])
    assert len(lines) == 1 and lines[0].startswith('analyze: error: '), stderr[-2000:]
    assert CASES[name][1] in lines[0], lines[0]
    assert 'Traceback' not in stderr
    assert not out.exists()
    assert not [p for p in out.parent.iterdir() if p.name.endswith('.partial')]


def test_output_folder_that_is_a_file_is_one_line_and_untouched(tmp_path):
    """--out naming an existing file: exit 1, one line, the file is unchanged."""
    good = _good(tmp_path / 'good')
    target = tmp_path / 'taken'
    target.write_text('keep me\n')
    proc = subprocess.run([ros2(), 'run', 'mrfob_tools', 'analyze', str(good), '--out',
                           str(target), '--quiet', '--no-figures'], capture_output=True,
                          text=True, timeout=120)
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert proc.returncode == 1 and len(lines) == 1, proc.stderr[-2000:]
    assert lines[0].startswith('analyze: error: cannot write')
    assert target.read_text() == 'keep me\n'
    assert not [p for p in tmp_path.iterdir() if p.name.endswith('.partial')]


def test_missing_metadata_with_intact_storage_is_recovered_not_refused(tmp_path):
    """A bag without metadata.yaml (a killed recorder) is analysed with a 'recovered' note."""
    bag = _copy(_good(tmp_path / 'good'), tmp_path / 'nometa', drop=['metadata.yaml'])
    proc = subprocess.run([ros2(), 'run', 'mrfob_tools', 'analyze', str(bag), '--out',
                           str(tmp_path / 'o'), '--quiet', '--no-figures'],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert 'recovered 6000 messages' in proc.stdout
    assert (tmp_path / 'o' / 'metrics.json').is_file()
