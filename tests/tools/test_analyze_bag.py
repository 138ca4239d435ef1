"""analyze/compare on synthetic bags whose metrics are known in closed form."""

from __future__ import annotations

import json
import math
import shutil

from mrfob_tools.analyze import analyze_bag, compare_bags, compare_main, load_run, main
from mrfob_tools.bag import BagWriter, encode_messages, NoDataError, write_run_bag
import numpy as np
import pytest

T = 5e-4  # controller period [s]
J_M, K = 0.14, 58.0


def _run(n: int = 8000):
    t = np.arange(n) * T
    return t, np.ones(n)


def _first_order(t, tau_ref, tau, offset=0.0):
    """tau_e of a first-order lag (time constant tau [s]) settling at tau_ref - offset."""
    y = np.zeros_like(t)
    level, y0, ts = tau_ref[0] - offset, 0.0, t[0]
    for i in range(t.size):
        if i and tau_ref[i] != tau_ref[i - 1]:
            y0, ts, level = y[i - 1], t[i], tau_ref[i] - offset
        y[i] = level + (y0 - level) * math.exp(-(t[i] - ts) / tau)
    return y


@pytest.fixture(scope='module')
def run_bag(tmp_path_factory):
    """Write a 4 s run with steps, an environment change and parameter changes.

    Steps at 0 s (to 1 N m) and 2 s (to -1 N m), first-order response with a constant
    0.02 N m offset, k_e 100 -> 1000 N m/rad at 1 s, J_r change at 2.5 s, P := 7 at 3 s;
    theta_dot = 2 rad/s, tau_frc_hat = 0.5 N m, e_frc = 0.8 t J.
    """
    path = tmp_path_factory.mktemp('bags') / 'steps'
    t, one = _run()
    tau_ref = np.where(t < 2.0, 1.0, -1.0)
    tau_e = _first_order(t, tau_ref, 0.02, offset=0.02)
    ctrl = {'tau_ref': tau_ref, 'tau_e': tau_e, 'tau_err': tau_ref - tau_e,
            'theta_dot': 2.0 * one, 'tau_frc_hat': 0.5 * one, 'mode': 'mrfob',
            'j_r': np.where(t < 2.5, 1.1 * J_M, 0.9 * J_M), 'f_r': 0.0,
            'omega_q': 2 * math.pi * 20, 'tick': np.arange(t.size)}
    gt = {'tau_frc': 0.4 * one, 'e_frc': 0.8 * t}
    env = {'j_e': 0.01, 'd_e': 1.0, 'k_e': np.where(t < 1.0, 100.0, 1000.0), 'q': 0.1 * t}
    write_run_bag(path, t, ctrl, ground_truth=gt, environment=env,
                  parameter_events=[(3.0, '/controller', {'P': 7.0})])
    return path, t, tau_ref, tau_e


def test_segments_start_at_environment_controller_and_parameter_changes(run_bag, tmp_path):
    """Boundaries fall on the tick of each change (1, 2.5, 3 s), each with its reason."""
    rep = analyze_bag(run_bag[0], tmp_path / 'out', progress=False)
    assert [s.t0 for s in rep.segments] == pytest.approx([0.0, 1.0, 2.5, 3.0], abs=1e-9)
    reasons = [s.reason for s in rep.segments]
    assert reasons[1] == 'environment: k_e 100 -> 1000'
    assert reasons[2].startswith('controller: J_r 0.154 -> 0.126')
    assert reasons[3] == 'controller.P := 7'
    assert rep.segments[3].params['P'] == 7.0 and 'P' not in rep.segments[2].params
    assert [s.params['k_e'] for s in rep.segments] == [100.0, 1000.0, 1000.0, 1000.0]


def test_step_metrics_of_a_first_order_response_match_the_closed_form(run_bag):
    """Settling times within a tick of the closed form; SSE = offset; overshoot = offset/size."""
    path, t, tau_ref, tau_e = run_bag
    rep = analyze_bag(path, None, progress=False)
    s0, s1 = rep.segments[0].metrics, rep.segments[1].metrics
    tau, e = 0.02, 0.02
    # segment 0: step 0 -> 1 N m at t = 0 (band 5 % of 1 N m around 1 N m)
    assert s0['step_like'] and s0['steps'] == 1
    assert s0['overshoot_pct'] == 0.0
    assert s0['settling_time'] == pytest.approx(tau * math.log((1 - e) / (0.05 - e)), abs=T)
    assert s0['steady_state_error'] == pytest.approx(e, abs=1e-12)
    # segment 1 starts mid-step at 1 s: only the step 1 -> -1 N m at 2 s counts (size 2 N m)
    assert s1['steps'] == 1
    y0 = tau_e[np.searchsorted(t, 2.0) - 1]
    size = abs(-1.0 - y0)
    # tau_e - tau_ref = -e + (size + e) exp(-t / tau): the offset now points back to the start
    expect = tau * math.log((size + e) / (0.05 * size + e))
    assert s1['settling_time'] == pytest.approx(expect, abs=T)
    assert s1['overshoot_pct'] == pytest.approx(100 * e / size, rel=1e-8)  # ends e beyond
    # segments without a step inside: no step metrics, but the RMSE of tau_err
    assert 'steps' not in rep.segments[3].metrics
    i0, i1 = rep.segments[3].i0, rep.segments[3].i1
    assert rep.segments[3].metrics['rmse_tau_err'] == pytest.approx(e, abs=1e-12)
    assert i1 - i0 == 2000


def test_energy_balance_per_segment_matches_the_closed_form(run_bag):
    """E_MR-FOB = 1 W x time, E_frc = 0.8 W x time, min eps = -0.2 W x segment length."""
    rep = analyze_bag(run_bag[0], None, progress=False)
    for s in rep.segments:
        span = (s.i1 - 1 - s.i0) * T
        assert s.metrics['E_MRFOB'] == pytest.approx(1.0 * span, rel=1e-12)
        assert s.metrics['E_frc'] == pytest.approx(0.8 * span, rel=1e-9)
        assert s.metrics['min_eps_frc'] == pytest.approx(-0.2 * span, rel=1e-9)
    assert rep.overall['min_eps_frc'] == pytest.approx(-0.2 * (8000 - 1) * T, rel=1e-9)


def test_sine_error_gives_rmse_amplitude_over_sqrt2_per_segment(tmp_path):
    """tau_err = A sin(2 pi 10 t) over whole periods gives RMSE = A / sqrt(2) in each segment."""
    t, one = _run()
    A = 0.3
    err = A * np.sin(2 * np.pi * 10 * t)
    ctrl = {'tau_ref': np.sin(2 * np.pi * t), 'tau_err': err, 'mode': 'none'}
    ctrl['tau_e'] = ctrl['tau_ref'] - err
    env = {'k_e': np.where(t < 1.0, 100.0, 2000.0)}
    write_run_bag(tmp_path / 'sine', t, ctrl, environment=env)
    rep = analyze_bag(tmp_path / 'sine', None, progress=False)
    assert len(rep.segments) == 2
    for s in rep.segments:
        assert s.metrics['rmse_tau_err'] == pytest.approx(A / math.sqrt(2), rel=1e-12)
        assert s.metrics['step_like'] is False
        assert s.passivity is None  # mode none: no MR-FOB parameters to judge
    assert rep.overall['rmse_tau_err'] == pytest.approx(A / math.sqrt(2), rel=1e-12)
    assert any('no sim_ground_truth' in n for n in rep.notes)
    assert 'E_frc' not in rep.overall


def test_ticks_without_tau_err_are_counted_not_averaged(tmp_path):
    """Stale ticks (tau_e NaN) leave the RMSE of the others, and are counted and noted."""
    t, _ = _run()
    A = 0.3
    err = A * np.sin(2 * np.pi * 10 * t)
    stale = (t >= 0.5) & (t < 0.6)  # 200 ticks, a whole number of 10 Hz periods
    err[stale] = np.nan
    ctrl = {'tau_ref': np.zeros_like(t), 'tau_err': err, 'tau_e': -err, 'mode': 'none'}
    write_run_bag(tmp_path / 'stale', t, ctrl)
    rep = analyze_bag(tmp_path / 'stale', None, progress=False)
    assert rep.overall['rmse_tau_err'] == pytest.approx(A / math.sqrt(2), rel=1e-12)
    assert rep.overall['max_abs_tau_err'] == pytest.approx(A, rel=1e-6)
    assert rep.overall['ticks_without_tau_err'] == int(np.count_nonzero(stale)) == 200
    assert any('200 of 8000 ticks have no tau_err' in n for n in rep.notes)


def test_controller_ticks_missing_from_the_bag_are_noted(tmp_path):
    """37 controller_state messages absent (tick counter gaps) and a restart: noted as 37."""
    t, _ = _run()
    tick = np.arange(t.size)
    tick[5000:] -= 5000  # the controller restarted: its counter starts again, nothing lost
    keep = np.ones(t.size, bool)
    keep[[10, 11, 12, 700, 7999]] = False  # 7999 is the last: not a gap anyone can see
    keep[3000:3033] = False
    ctrl = {'tau_ref': np.zeros(keep.sum()), 'tau_err': np.zeros(keep.sum()),
            'tau_e': np.zeros(keep.sum()), 'mode': 'none', 'tick': tick[keep]}
    write_run_bag(tmp_path / 'gaps', t[keep], ctrl)
    rep = analyze_bag(tmp_path / 'gaps', None, progress=False)
    assert [n for n in rep.notes if 'ticks missing' in n] == [
        f'37 controller ticks missing from /controller_state (tick counter gaps: lost in '
        f'transport or by the recorder; {keep.sum()} present)']


@pytest.mark.parametrize('lag', [0.0, 0.6])
def test_ground_truth_a_loop_latency_before_each_tick_is_that_ticks(tmp_path, lag):
    """A period's ground truth, stamped ``lag`` T before its tick, is that tick's.

    lag 0: lockstep; 0.6: a real-time loop latency. A tick whose sample is not there (here: it
    came after the tick) is missing, not given the previous period's, (1 + lag) T before it.
    """
    t, one = _run()
    e_frc = 0.8 * t
    e_frc[-1] = np.nan  # the last tick starts no period
    truth_t = t - lag * T
    truth_t[100] = t[100] + 0.2 * T
    ctrl = {'tau_ref': one, 'tau_e': one, 'tau_err': 0.0 * one, 'mode': 'none'}
    write_run_bag(tmp_path / 'rt', t, ctrl, ground_truth={'tau_frc': 0.4 * one, 'e_frc': e_frc},
                  ground_truth_t=truth_t)
    run = load_run(tmp_path / 'rt')
    assert np.isnan(run.E_frc[100]) and np.isnan(run.E_frc[-1])
    others = np.delete(np.arange(t.size - 1), 100)
    np.testing.assert_array_equal(run.E_frc[others], e_frc[others])
    assert [n for n in run.notes if n.startswith('ground truth missing')] == [
        'ground truth missing at 1 of 8000 ticks (energy metrics use the ticks where it is '
        'present)']


@pytest.mark.parametrize(('gaps', 'note'), [
    ((), None), ((100, 200, 300), 'ground truth missing at 3 of 8000 ticks')])
def test_only_real_ground_truth_gaps_are_noted(tmp_path, gaps, note):
    """The last tick has no ground truth by design (it starts no period): not a gap."""
    t, one = _run()
    e_frc = 0.8 * t
    e_frc[[*gaps, -1]] = np.nan
    ctrl = {'tau_ref': one, 'tau_e': one, 'tau_err': 0.0 * one, 'mode': 'none'}
    write_run_bag(tmp_path / 'gt', t, ctrl, ground_truth={'tau_frc': 0.4 * one, 'e_frc': e_frc})
    rep = analyze_bag(tmp_path / 'gt', None, progress=False)
    noted = [n for n in rep.notes if n.startswith('ground truth missing')]
    if note is None:
        assert noted == []
    else:
        assert len(noted) == 1 and note in noted[0]
    assert rep.overall['E_frc'] == pytest.approx(0.8 * t[-2], rel=1e-12)


def test_second_order_overshoot_matches_exp_formula(tmp_path):
    """A damped step response (zeta = 0.3) has overshoot 100 exp(-zeta pi / sqrt(1 - zeta^2))."""
    t, _ = _run(4000)
    zeta, wn = 0.3, 60.0
    wd = wn * math.sqrt(1 - zeta**2)
    y = 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2)
                                      * np.sin(wd * t))
    r = np.ones_like(t)
    write_run_bag(tmp_path / 'so', t, {'tau_ref': r, 'tau_e': y, 'tau_err': r - y,
                                        'mode': 'none'})
    rep = analyze_bag(tmp_path / 'so', None, progress=False)
    expected = 100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    assert rep.segments[0].metrics['overshoot_pct'] == pytest.approx(expected, rel=2e-3)


def test_passivity_verdict_is_the_check_of_the_parameters_in_force(run_bag):
    """Each MR-FOB segment's verdict equals check_mrfob_parameters on its J_r, f_r, omega_q."""
    from mrfob_control.core.passivity import check_mrfob_parameters, PDClosed

    rep = analyze_bag(run_bag[0], None, progress=False)
    for s in rep.segments:
        p = s.params
        kw = {'pd': PDClosed(P=p['P'], D=p['D'])} if 'P' in p and 'D' in p else {}
        direct = check_mrfob_parameters(J_M, K, p['J_r'], p['f_r'], p['omega_q'], **kw)
        assert s.passivity['continuous']['passive'] == direct.passive
    # J_r = 1.1 J_m before 2.5 s, 0.9 J_m after: the continuous verdicts differ
    assert rep.segments[0].passivity['continuous']['passive'] is True
    assert rep.segments[2].passivity['continuous']['passive'] is False


def test_outputs_are_written_and_consistent(run_bag, tmp_path):
    """JSON, Markdown, CSV (one row per tick) and PNG figures are written and agree."""
    out = tmp_path / 'out'
    rep = analyze_bag(run_bag[0], out, progress=False)
    data = json.loads((out / 'metrics.json').read_text())
    assert len(data['segments']) == 4 and data['ticks'] == 8000
    assert data['segments'][0]['metrics']['rmse_tau_err'] == rep.segments[0].metrics[
        'rmse_tau_err']
    md = (out / 'metrics.md').read_text()
    # Two tables (metrics, what happened): header, four segments, whole run each.
    assert md.count('\n| ') == 2 * (1 + 4 + 1)
    assert '"min eps" measures this run' in md
    csv = np.genfromtxt(out / 'signals.csv', delimiter=',', names=True)
    assert csv.shape == (8000,)
    assert np.allclose(csv['tau_e'], run_bag[3], rtol=1e-9, atol=1e-12)
    assert csv['segment'][[0, 2000, 5000, 6000]].tolist() == [0, 1, 2, 3]
    # A run of its own: figures named after the run (the bag's name), not the paper's.
    assert sorted(f.name for f in out.glob('*.png')) == [
        'steps_changes.png', 'steps_energy.png', 'steps_tracking.png']
    for name in ('steps_changes.png', 'steps_energy.png', 'steps_tracking.png'):
        assert (out / name).read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert rep.files['fig5'] == out / 'steps_tracking.png'
    assert rep.files['fig7'] == out / 'steps_changes.png'
    assert rep.files['fig4'] == out / 'steps_energy.png'


def test_a_paper_scenario_keeps_the_paper_figure_names(run_bag, tmp_path):
    """protocol='fig7' (as experiment runs it) gives fig4/5/7.png; else the label names them."""
    out = tmp_path / 'paper'
    analyze_bag(run_bag[0], out, progress=False, protocol='fig7')
    assert sorted(f.name for f in out.glob('*.png')) == ['fig4.png', 'fig5.png', 'fig7.png']
    own = analyze_bag(run_bag[0], tmp_path / 'own', progress=False, label='live tuning (rt)')
    assert own.files['fig5'].name == 'live_tuning_rt_tracking.png'


def test_change_points_are_labelled_with_what_changed(run_bag):
    """Each boundary's label: the state changes with old and new value, parameter sets too."""
    from mrfob_tools.analyze.report import _change_label

    rep = analyze_bag(run_bag[0], None, progress=False)
    segs = rep.segments
    labels = [_change_label(s.reason, prev.params)
              for prev, s in zip(segs, segs[1:], strict=False)]
    assert labels == ['k_e 100 \u2192 1000', 'J_r 0.154 \u2192 0.126', 'P := 7']
    # A parameter set with its old value known, shown once when the state shows it too.
    before = {'J_r': 0.154, 'P': 5.0, 'k_e': 5.0}
    assert _change_label('controller: J_r 0.154 -> 0.2; controller.J_r := 0.2; '
                         'controller.P := 7', before) == 'J_r 0.154 \u2192 0.2, P 5 \u2192 7'
    assert _change_label('environment: J_e 0.001 -> 1; environment: d_e 0.141421 -> 20; '
                         'environment: k_e 5 -> 100', before) == (
        'J_e 0.001 \u2192 1, d_e 0.1414 \u2192 20, k_e 5 \u2192 100')
    assert _change_label('controller: mode mrfob -> dob', before) == 'mode mrfob \u2192 dob'


def test_compare_puts_runs_side_by_side(run_bag, tmp_path):
    """Compare analyses each bag and writes one table with a row per run segment and Fig. 7."""
    other = tmp_path / 'copy'
    shutil.copytree(run_bag[0], other)
    cmp = compare_bags([run_bag[0], other], tmp_path / 'cmp', labels=['a', 'b'],
                       progress=False)
    assert [r['run'] for r in cmp.rows] == ['a'] * 5 + ['b'] * 5
    assert cmp.rows[0]['metrics'] == cmp.rows[5]['metrics']
    assert (tmp_path / 'cmp' / 'a' / 'metrics.json').is_file()
    assert (tmp_path / 'cmp' / 'comparison_changes.png').read_bytes()[:4] == b'\x89PNG'
    assert (tmp_path / 'cmp' / 'comparison_tracking.png').read_bytes()[:4] == b'\x89PNG'
    assert not list((tmp_path / 'cmp').glob('fig*.png'))
    paper = compare_bags([run_bag[0], other], tmp_path / 'paper', labels=['a', 'b'],
                         progress=False, protocol='fig7')
    assert paper.files['fig7_compare'] == tmp_path / 'paper' / 'fig7_compare.png'
    assert paper.files['fig5_compare'].name == 'fig5_compare.png'
    assert compare_main([str(run_bag[0]), str(other), '--out', str(tmp_path / 'c2'),
                         '--quiet', '--no-figures']) == 0


def _no_mrfob_bag(path):
    with BagWriter(path) as w:
        c = w.add_connection('/clock', 'rosgraph_msgs/msg/Clock')
        w.write(c, 1, b'\x00\x01\x00\x00' + bytes(8))
    return path


def _truncated(path, src):
    shutil.copytree(src, path)
    f = next(path.glob('*.mcap'))
    with f.open('r+b') as fh:
        fh.truncate(f.stat().st_size // 2)
    return path


@pytest.mark.parametrize(('make', 'match'), [
    (lambda p, src: (p.write_text('x\n'), p)[1], 'is not a bag'),
    (lambda p, src: (p.write_bytes(b''), p)[1], 'empty'),
    (lambda p, src: (p.mkdir(), p)[1], 'is not a bag'),
    (lambda p, src: _no_mrfob_bag(p), 'no mrfob topics'),
    (lambda p, src: _truncated(p, src), 'truncated or damaged'),
    (lambda p, src: p / 'nothing', 'no such bag'),
])
def test_bad_input_exits_1_with_one_line(run_bag, tmp_path, capsys, make, match):
    """Each bad input makes analyze exit with status 1 and print a single error line."""
    path = make(tmp_path / 'bad', run_bag[0])
    assert main([str(path), '--out', str(tmp_path / 'o'), '--quiet']) == 1
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and err.startswith('analyze: error: ') and match in err


def test_missing_metadata_is_recovered_and_truncated_bag_with_recover_works(run_bag, tmp_path):
    """Without metadata.yaml the run is analysed with a note; --recover reads a cut prefix."""
    bag = tmp_path / 'nometa'
    shutil.copytree(run_bag[0], bag)
    (bag / 'metadata.yaml').unlink()
    rep = analyze_bag(bag, None, progress=False)
    assert rep.run.t.size == 8000 and any('recovered' in n for n in rep.notes)
    cut = _truncated(tmp_path / 'cut', run_bag[0])
    assert main([str(cut), '--recover', '--out', str(tmp_path / 'o'), '--quiet',
                 '--no-figures']) == 0
    rep = analyze_bag(cut, None, recover=True, progress=False)
    assert 0 < rep.run.t.size < 8000


def test_missing_ground_truth_is_a_note_unless_energy_is_required(tmp_path, capsys):
    """Without sim_ground_truth energy metrics are omitted; --energy turns it into an error."""
    t, _ = _run(2000)
    write_run_bag(tmp_path / 'ng', t, {'tau_ref': np.ones_like(t), 'mode': 'none'})
    assert main([str(tmp_path / 'ng'), '--out', str(tmp_path / 'o'), '--quiet']) == 0
    assert 'energy metrics (E_frc, E_MR-FOB, min eps_frc) omitted' in capsys.readouterr().out
    with pytest.raises(NoDataError, match='energy metrics were requested'):
        analyze_bag(tmp_path / 'ng', None, energy=True, progress=False)
    assert main([str(tmp_path / 'ng'), '--energy', '--quiet']) == 1
    assert capsys.readouterr().err.count('\n') == 1


def test_progress_is_reported_on_stderr_for_long_bags(tmp_path, capsys):
    """A bag of 150,000 messages prints at least one progress line ending at 100 %."""
    t = np.arange(50_000) * T
    write_run_bag(tmp_path / 'long', t, {'tau_ref': np.ones_like(t)},
                  ground_truth={}, environment={})
    analyze_bag(tmp_path / 'long', None)
    err = capsys.readouterr().err
    assert '100.0 % (150000/150000 messages)' in err


def _logged_in_order(path, order, repeat=()):
    """Bag of controller, ground-truth and actuator states logged in ``order`` (log time kept).

    Header stamps are t_k = k T; message k carries tau_ref = k, e_frc = 0.8 t_k, theta = t_k^2;
    ``repeat`` lists ticks whose stamp is that of the tick before.
    """
    n = order.size
    k = np.arange(n)
    k_stamp = k.copy()
    for i in repeat:
        k_stamp[i] = k_stamp[i - 1]
    stamp = 1_000_000_000 + k_stamp * 500_000
    t = (stamp - stamp[0]) * 1e-9
    head = {'header.stamp.sec': stamp // 1_000_000_000,
            'header.stamp.nanosec': stamp % 1_000_000_000}
    topics = [('/controller_state', 'mrfob_interfaces/msg/ControllerState',
               {'tau_ref': k * 1.0, 'theta_dot': 2.0 * t, 'tau_frc_hat': 0.5 + 0 * t}),
              ('/sim_ground_truth', 'mrfob_interfaces/msg/SimGroundTruth', {'e_frc': 0.8 * t}),
              ('/actuator_state', 'mrfob_interfaces/msg/ActuatorState', {'theta': t * t})]
    with BagWriter(path) as w:
        streams = []
        for topic, msgtype, fields in topics:
            values = {name: v[order] for name, v in {**head, **fields}.items()}
            streams.append((w.add_connection(topic, msgtype),
                            encode_messages(msgtype, n, values)))
        for i in range(n):  # arrival order; the log time increases, the stamps do not
            for conn, datas in streams:
                w.write(conn, 1_000_000_000 + i * 500_000, datas[i])
    return path


def test_messages_logged_out_of_stamp_order_are_aligned_by_stamp(tmp_path):
    """Shuffled arrival gives the run of the sorted bag; a repeated stamp is one tick, noted."""
    n = 600
    shuffled = np.random.default_rng(3).permutation(n)
    a = load_run(_logged_in_order(tmp_path / 'sorted', np.arange(n)))
    b = load_run(_logged_in_order(tmp_path / 'shuffled', shuffled))
    assert np.array_equal(a.tau_ref, np.arange(n)) and np.array_equal(b.tau_ref, a.tau_ref)
    for name in ('t', 'E_frc', 'E_MRFOB', 'eps_frc', 'theta_dot'):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    # E_MR-FOB from the displacement of theta = t^2: 0.5 (t_k^2 - t_0^2)
    assert np.allclose(a.E_MRFOB, 0.5 * a.t ** 2, rtol=1e-12, atol=1e-15)
    c = load_run(_logged_in_order(tmp_path / 'repeated', shuffled, repeat=(10, 11, 300)))
    assert c.t.size == n - 3
    assert '3 controller_state messages with repeated stamps ignored' in c.notes
    arrival = np.argsort(shuffled)  # arrival[k]: when message k was logged
    for same in ((9, 10, 11), (299, 300)):  # of the messages of one stamp the first logged counts
        first = min(same, key=lambda k: arrival[k])
        assert [k for k in same if k in c.tau_ref] == [first]


def test_what_happened_is_counted_and_kept_out_of_the_rmse(tmp_path):
    """Stale and environment-lost ticks are counted per segment and left out of the RMSE."""
    t = np.arange(1000) * 5e-4
    err = np.full(t.size, 0.1)
    err[100:150] = 5.0  # a stale stretch: the controller commanded 0 N m
    stale = np.zeros(t.size, dtype=bool)
    stale[100:150] = True
    lost = np.zeros(t.size, dtype=bool)
    lost[600:620] = True
    err[600:620] = 3.0
    sat = np.zeros(t.size, dtype=bool)
    sat[700:703] = True
    bag = write_run_bag(tmp_path / 'flags', t, {
        'tau_ref': 0.6, 'tau_e': 0.6 - err, 'tau_err': err, 'mode': 'mrfob', 'j_r': 0.154,
        'f_r': 0.0, 'omega_q': 125.7, 'stale_input': stale, 'environment_lost': lost,
        'saturated': sat}, environment={'j_e': np.where(t < 0.25, 0.001, 1.0), 'd_e': 0.1,
                                       'k_e': 5.0})
    rep = analyze_bag(bag, None, progress=False)
    first, second = rep.segments[0].metrics, rep.segments[1].metrics
    assert (first['stale_input_ticks'], first['ticks_excluded']) == (50, 50)
    assert (second['environment_lost_ticks'], second['saturated_ticks']) == (20, 3)
    assert second['ticks_excluded'] == 20
    assert first['rmse_tau_err'] == pytest.approx(0.1, rel=1e-12)
    assert second['rmse_tau_err'] == pytest.approx(0.1, rel=1e-12)
    assert rep.overall['ticks_excluded'] == 70
    assert 'environment_lost' in rep.markdown()
    # Embedded under a report's ## section: its headings one level below (### and ####).
    headings = [ln.split(' ')[0] for ln in rep.markdown(level=3).splitlines()
                if ln.startswith('#')]
    assert headings == ['###'] + ['####'] * (len(headings) - 1) and len(headings) >= 3
    assert [ln for ln in rep.markdown().splitlines() if ln.startswith('# ')] == [
        ln[2:] for ln in rep.markdown(level=3).splitlines() if ln.startswith('### ')]


def test_an_unknown_environment_value_is_no_change_point():
    """NaN (no environment state yet, or none for a while) starts no segment; a real change does.

    A real-time bag began with the ticks before the first environment state: "J_e nan ->
    0.001" was listed as a change point (a 0.008 s segment 0).
    """
    from types import SimpleNamespace

    from mrfob_tools.analyze.segments import _changes

    nan = math.nan
    t = np.arange(8) * 0.5e-3
    run = SimpleNamespace(
        has_env=True, t=t, params=[],
        mode=np.array(['mrfob'] * 8), j_r=np.full(8, 0.154), f_r=np.full(8, 0.26),
        omega_q=np.full(8, 125.66),
        j_e=np.array([nan, nan, 0.001, 0.001, nan, 0.001, 1.0, 1.0]),
        d_e=np.array([nan, nan, 0.1414, 0.1414, nan, 0.1414, 20.0, 20.0]),
        k_e=np.array([nan, nan, 5.0, 5.0, nan, 5.0, 100.0, 100.0]))
    assert _changes(run) == [(t[6], 'environment: J_e 0.001 -> 1'),
                             (t[6], 'environment: d_e 0.1414 -> 20'),
                             (t[6], 'environment: k_e 5 -> 100')]
    run.j_r = np.array([0.154] * 3 + [0.2] * 5)
    assert (t[3], 'controller: J_r 0.154 -> 0.2') in _changes(run)


def _late_environment_bag(path, t_env: float, t_set: float):
    """Write 2 s of controller states (J_r 0.154 -> 0.2 at ``t_set``), environment from t_env."""
    t, _ = _run(4000)
    t_ns = 1_000_000_000 + np.round(t * 1e9).astype(np.int64)
    stamps = {'header.stamp.sec': t_ns // 1_000_000_000,
              'header.stamp.nanosec': t_ns % 1_000_000_000}
    ctrl = encode_messages('mrfob_interfaces/msg/ControllerState', t.size, {
        **stamps, 'mode': 'none', 'j_r': np.where(t < t_set, 0.154, 0.2),
        'tick': np.arange(t.size)})
    late = t >= t_env
    env = encode_messages('mrfob_interfaces/msg/EnvironmentState', int(late.sum()), {
        **{k: v[late] for k, v in stamps.items()}, 'j_e': 1.0, 'd_e': 20.0, 'k_e': 100.0})
    with BagWriter(path) as w:
        cs = w.add_connection('/controller_state', 'mrfob_interfaces/msg/ControllerState')
        es = w.add_connection('/environment_state', 'mrfob_interfaces/msg/EnvironmentState')
        j = 0
        for i, stamp in enumerate(t_ns):
            w.write(cs, int(stamp), ctrl[i])
            if late[i]:
                w.write(es, int(stamp), env[j])
                j += 1
    return path


def test_a_segment_shows_the_environment_that_arrives_during_it(tmp_path):
    """Environment from 0.3 s, J_r set at 1 s: both segments show J_e 1, d_e 20, k_e 100."""
    rep = analyze_bag(_late_environment_bag(tmp_path / 'late', 0.3, 1.0), None, progress=False)
    assert [s.t0 for s in rep.segments] == pytest.approx([0.0, 1.0])
    for s in rep.segments:
        assert (s.params['J_e'], s.params['d_e'], s.params['k_e']) == (1.0, 20.0, 100.0)
    assert rep.segments[1].reason == 'controller: J_r 0.154 -> 0.2'
    assert '| 0 | 0.000 | 1.000 | none | 0.154 | 0 | 0 | 1 | 20 | 100 |' in rep.markdown()


def test_an_environment_first_known_in_a_later_segment_is_listed_there(tmp_path):
    """Environment from 1.5 s, after the cut at 1 s: segment 1 says where its values begin."""
    rep = analyze_bag(_late_environment_bag(tmp_path / 'later', 1.5, 1.0), None,
                      progress=False)
    s0, s1 = rep.segments
    assert math.isnan(s0.params['k_e'])
    assert s1.params['k_e'] == 100.0
    assert s1.reason == ('controller: J_r 0.154 -> 0.2; environment: first state at 1.500 s: '
                         'J_e 1, d_e 20, k_e 100')


def test_the_whole_run_has_no_min_eps_where_no_segment_has_energies(tmp_path):
    """Ground truth at every other tick (real time): no segment and no 'all' row energies."""
    t, one = _run()
    e_frc = 0.8 * t
    e_frc[1::2] = np.nan
    ctrl = {'tau_ref': one, 'tau_e': one, 'tau_err': 0.0 * one, 'mode': 'none',
            'tau_frc_hat': 0.5 * one, 'theta_dot': 2.0 * one}
    write_run_bag(tmp_path / 'rt', t, ctrl, ground_truth={'tau_frc': 0.4 * one, 'e_frc': e_frc},
                  environment={'k_e': np.where(t < 2.0, 100.0, 1000.0)})
    rep = analyze_bag(tmp_path / 'rt', None, progress=False)
    assert len(rep.segments) == 2
    for met in [rep.overall, *(s.metrics for s in rep.segments)]:
        assert met['ground_truth_ticks'] > 0
        assert not {'E_frc', 'E_MRFOB', 'min_eps_frc'} & set(met)
    all_row = next(ln for ln in rep.markdown().splitlines() if ln.startswith('| all |'))
    assert all_row.split('|')[15:18] == [' - ', ' - ', ' - ']


def test_a_value_set_again_is_one_change(tmp_path):
    """J_r := 0.2 announced four times (a resent request) and P := 5 twice: two changes."""
    t, _ = _run()
    ctrl = {'tau_ref': np.zeros_like(t), 'tau_err': np.zeros_like(t), 'mode': 'none',
            'j_r': np.where(t < 1.0, 0.154, 0.2)}
    events = [(0.0, '/controller', {'J_r': 0.154}), (1.0, '/controller', {'J_r': 0.2}),
              (1.5, '/controller', {'J_r': 0.2}), (1.6, '/controller', {'J_r': 0.2}),
              (1.7, '/controller', {'J_r': 0.2}), (2.5, '/controller', {'P': 5.0}),
              (3.0, '/controller', {'P': 5.0}), (3.5, '/controller', {'J_r': 0.3})]
    write_run_bag(tmp_path / 'again', t, ctrl, parameter_events=events)
    rep = analyze_bag(tmp_path / 'again', None, progress=False)
    assert [s.reason for s in rep.segments] == [
        'start of run', 'controller.J_r := 0.2; controller: J_r 0.154 -> 0.2',
        'controller.P := 5', 'controller.J_r := 0.3']
    assert [s.t0 for s in rep.segments] == pytest.approx([0.0, 1.0, 2.5, 3.5])
    assert len(rep.to_dict()['parameter_events']) == len(events)  # all of them, as recorded


def test_progress_counts_the_messages_read_and_names_the_topics_skipped(tmp_path, capsys):
    """100,000 messages of the topics analysed, 3,000 of /tau_ref not needed: both said."""
    n = 50_000
    t_ns = 1_000_000_000 + np.arange(n, dtype=np.int64) * 500_000
    stamps = {'header.stamp.sec': t_ns // 1_000_000_000,
              'header.stamp.nanosec': t_ns % 1_000_000_000}
    path = tmp_path / 'big'
    with BagWriter(path) as w:
        for topic, msgtype, m, fields in (
                ('/controller_state', 'ControllerState', n, {'mode': 'none'}),
                ('/environment_state', 'EnvironmentState', n, {'k_e': 100.0}),
                ('/tau_ref', 'TorqueReference', 3000, {})):
            conn = w.add_connection(topic, f'mrfob_interfaces/msg/{msgtype}')
            datas = encode_messages(conn.msgtype, m, {
                **fields, **{k: v[:m] for k, v in stamps.items()}})
            for stamp, data in zip(t_ns[:m], datas, strict=True):
                w.write(conn, int(stamp), data)
    analyze_bag(path, None)
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines[-1] == (f'analyze: reading {path}: 100.0 % (100000/100000 messages; '
                         'not needed: 3000 of /tau_ref)')
