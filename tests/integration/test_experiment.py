"""Record -> analyse round trip of the experiment runner on a short lockstep protocol."""

from __future__ import annotations

import dataclasses

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from mrfob_tools.analyze import load_run
from mrfob_tools.bag import decode_messages, is_fixed_layout, open_bag, read_raw
from mrfob_tools.experiment import run_experiment
from mrfob_tools.offline.runner import simulate
from mrfob_tools.offline.scenario import load_scenario, with_derivative_on
import numpy as np
import pytest
from rosbags.highlevel import AnyReader

DURATION = 0.5  # s per run
OTHER = {'error': 'measurement', 'measurement': 'error'}


@pytest.fixture(scope='module')
def experiment(tmp_path_factory):
    out = tmp_path_factory.mktemp('experiment')
    report = run_experiment(out, duration=DURATION, log=lambda m: None)
    return out, report


@pytest.fixture(scope='module')
def experiment_measurement(tmp_path_factory):
    out = tmp_path_factory.mktemp('experiment_measurement')
    report = run_experiment(out, duration=DURATION, log=lambda m: None,
                            derivative_on='measurement')
    return out, report


FORMS = pytest.mark.parametrize(('form', 'run'), [('error', 'experiment'),
                                                  ('measurement', 'experiment_measurement')])


@FORMS
def test_bags_hold_exactly_the_offline_run(form, run, request):
    """Every bag's tau_err, tau_e, tau_m equal the offline split runner's, all ticks present.

    For both derivative forms: the bags of ``--derivative-on measurement`` equal the offline
    runner with that form, not the default one.
    """
    out, _ = request.getfixturevalue(run)
    sc = with_derivative_on(load_scenario('fig7'), form)
    plant = dataclasses.replace(sc.plant, duration=DURATION, coupling='split_extrapolate')
    bags = sorted((out / 'bags').iterdir())
    assert len(bags) == len(sc.controllers) == 4
    largest_E_MRFOB = 0.0
    for bag, spec in zip(bags, sc.controllers, strict=True):
        run = load_run(bag)
        offline = simulate(plant, spec.params, sc.reference)
        assert len(run.t) == len(offline.t) == round(DURATION * 2000) + 1
        for name in ('tau_err', 'tau_e', 'tau_m', 'tau_frc_hat'):
            np.testing.assert_allclose(getattr(run, name), getattr(offline, name), rtol=0,
                                       atol=1e-12, err_msg=f'{bag.name}: {name}')
        # Energies (eqs. 19-20) from the bag's ground truth and theta, as offline computes
        # them; the last tick starts no period, so it has no ground truth.
        assert run.has_truth and np.isnan(run.E_frc[-1])
        for name in ('E_frc', 'E_MRFOB', 'eps_frc'):
            a, b = getattr(run, name)[:-1], getattr(offline, name)[:-1]
            scale = max(np.max(np.abs(b)), 1e-12)
            assert np.max(np.abs(a - b)) <= 1e-9 * scale, f'{bag.name}: {name}'
        largest_E_MRFOB = max(largest_E_MRFOB, float(np.max(np.abs(offline.E_MRFOB))))
        # The other form differs on the first reference step's ticks (the kick).
        other = simulate(plant, dataclasses.replace(spec.params, pd=dataclasses.replace(
            spec.params.pd, derivative_on=OTHER[form])), sc.reference)
        assert np.max(np.abs(other.tau_m - run.tau_m)) > 5.0
    assert largest_E_MRFOB > 1e-4  # the MR-FOB runs generate energy [J]: compared, not zeros


@FORMS
def test_report_table_matches_offline_rmse(form, run, request):
    """report.md lists, per controller, the bag RMSE equal to the offline one (6 digits)."""
    _, report = request.getfixturevalue(run)
    text = report.read_text()
    assert f'the PD derivative on the {form} (`derivative_on`)' in text
    rows = [ln for ln in text.splitlines() if ln.startswith('| PD')]
    table = [r for r in rows if r.count('|') == 4]
    assert len(table) == 4
    for row in table:
        _, label, bag, offline, _ = (c.strip() for c in row.split('|'))
        assert float(bag) == pytest.approx(float(offline), rel=1e-5), label
    assert (report.parent / 'comparison.png').stat().st_size > 10_000


def _tables(text: str) -> list[str]:
    """Return the header rows of the report's Markdown tables, in order."""
    lines = text.splitlines()
    return [lines[i] for i in range(len(lines) - 1)
            if lines[i].startswith('|') and lines[i + 1].startswith('|---')]


def test_both_forms_write_the_same_report_with_the_comparison(experiment,
                                                             experiment_measurement):
    """The measurement form's report has the default's tables, columns and figures.

    Both end with the section on both derivative forms (per controller and environment, the
    paper's claims, the linear loop, the remedies), which is the same in both: it runs both
    forms on the whole protocol offline.
    """
    (_, a), (_, b) = experiment, experiment_measurement
    ta, tb = a.read_text(), b.read_text()
    assert _tables(ta) == _tables(tb)
    assert len(_tables(ta)) == 2 + 4  # bags, bag vs offline; the comparison's four
    section = '## The PD derivative on the error or on the measurement'
    assert ta[ta.index(section):] == tb[tb.index(section):]
    assert '| 7d | MR-FOB f_r = f_m' in ta
    for report in (a, b):
        assert (report.parent / 'derivative_forms.png').stat().st_size > 10_000


def test_bag_opens_with_anyreader_without_registration(experiment):
    """The bag decodes with rosbags' AnyReader from its own stored definitions."""
    out, _ = experiment
    bag = sorted((out / 'bags').iterdir())[2]
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == '/controller_state']
        assert conns
        first = next(reader.messages(connections=conns))
        msg = reader.deserialize(first[2], conns[0].msgtype)
        assert msg.mode == 'mrfob'


def _field(msg, path: str):
    for name in path.split('.'):
        msg = getattr(msg, name)
    return msg


def test_every_message_decodes_with_the_independent_mcap_ros2_reader(experiment):
    """mcap_ros2 decodes every message of every topic from the file's schemas; values agree.

    mcap-ros2-support parses the ros2msg schemas stored in the file and decodes CDR with code
    of its own (neither rosbags nor this project's reader): its counts per topic equal
    open_bag's, every numeric field of the fixed-layout topics (the mrfob messages included)
    equals the project's bulk decoder's, and every field of the others (parameter events,
    diagnostics) equals rosbags', message by message.
    """
    out, _ = experiment
    bag_dir = sorted((out / 'bags').iterdir())[2]
    decoded: dict[str, list] = {}
    schemas = set()
    for path in sorted(bag_dir.glob('*.mcap')):
        with path.open('rb') as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            summary = reader.get_summary()
            assert summary is not None and summary.chunk_indexes, path.name
            for schema, channel, _, msg in reader.iter_decoded_messages(log_time_order=False):
                assert schema.encoding == 'ros2msg' and channel.message_encoding == 'cdr'
                schemas.add(schema.name)
                decoded.setdefault(channel.topic, []).append(msg)
    bag = open_bag(bag_dir)
    assert {t: len(m) for t, m in decoded.items()} == {t: i.count for t, i in bag.topics.items()}
    assert {'mrfob_interfaces/msg/ControllerState', 'mrfob_interfaces/msg/ActuatorState',
            'mrfob_interfaces/msg/SimGroundTruth', 'mrfob_interfaces/msg/EnvironmentState',
            'rcl_interfaces/msg/ParameterEvent'} <= schemas
    raw = read_raw(bag)
    compared = 0
    for topic, info in bag.topics.items():
        if not is_fixed_layout(bag.typestore, info.msgtype):  # ParameterEvent, diagnostics
            for a, b in zip(raw[topic].data, decoded[topic], strict=True):
                _assert_same_message(bag.deserialize(a, info.msgtype), b, topic)
            compared += 1
            continue
        ours = decode_messages(raw[topic].data, info.msgtype, bag.typestore)
        for name, values in ours.items():
            if values.dtype.kind in 'biuf':
                theirs = np.array([_field(m, name) for m in decoded[topic]], dtype=values.dtype)
                np.testing.assert_array_equal(theirs, values, err_msg=f'{topic} {name}')
                compared += 1
    assert compared > 40  # the numeric fields of the five mrfob topics, not a handful
    ticks = [m.tick for m in decoded['/controller_state']]
    assert ticks == list(range(ticks[0], ticks[0] + len(ticks)))
    assert {m.mode for m in decoded['/controller_state']} == {'mrfob'}
    assert decoded['/controller_state'][0].j_r == 0.154
    assert len(decoded['/controller_state']) == round(DURATION * 2000) + 1


def _assert_same_message(ours, theirs, where: str) -> None:
    """Field by field, recursively: a rosbags message equals an mcap_ros2 one."""
    if isinstance(ours, (list, tuple, np.ndarray)):
        assert len(ours) == len(theirs), where
        for i, (a, b) in enumerate(zip(ours, theirs, strict=True)):
            _assert_same_message(a, b, f'{where}[{i}]')
    elif dataclasses.is_dataclass(ours):
        for field in dataclasses.fields(ours):
            if field.name != '__msgtype__' and not field.name.isupper():  # not constants
                _assert_same_message(getattr(ours, field.name), getattr(theirs, field.name),
                                     f'{where}.{field.name}')
    elif isinstance(ours, float):
        assert ours == theirs or (np.isnan(ours) and np.isnan(theirs)), where  # NaN defaults
    else:
        assert ours == theirs, where


def test_a_failing_run_is_named_with_the_end_of_its_log(tmp_path):
    """A run whose process fails raises naming the run, its status and its log's last lines."""
    from mrfob_tools.experiment import _record_runs

    lines = []
    with pytest.raises(RuntimeError, match=r'^run 1 \(PD\) failed with status 1') as failed:
        _record_runs('no_such_scenario', ['PD'], [tmp_path / 'bag'], 0.1, 0.1, lines.append,
                     bars=False, analyses=[tmp_path / 'runs' / 'PD'], jobs=2)
    assert 'no_such_scenario' in str(failed.value).split('\n', 1)[1]  # the worker's error
    assert lines[-1] == f'[1/1] PD: recording {tmp_path / "bag"}'
