"""The arm through its nodes: the arm plant node, the outer loop node and the controller.

Launch-free, real nodes in this process. Lockstep through the nodes with the recorder equals
the offline runner bit for bit (the bag read back); the arm's JointState holds the link and the
motor side, clamps, cuts after command_timeout and drops a bad command; the outer loop's
reference is its offline update on the states it reads; the three nodes close the loop in
real time (the push reached at the surface).
"""

from __future__ import annotations

from dataclasses import replace
import math
import time

from geometry_msgs.msg import WrenchStamped
from mrfob_control.interfaces import array_step, COMMAND_QOS
from mrfob_control.ros.timing import state_qos
from mrfob_sim.arm_node import ArmNode, MOTOR_SUFFIX
from mrfob_sim.core.arm import ARM_JOINTS, ArmParams
from mrfob_sim.core.arm.outer_loop import HoldGains, OuterLoop
from mrfob_sim.outer_loop_node import OuterLoopNode
from mrfob_tools.arm.nodes import arm_node_parameters, read_arm_bag, run_arm_nodes
from mrfob_tools.arm.protocol import ArmProtocol, default_controllers
from mrfob_tools.arm.runner import run_arm
import numpy as np
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

QOS = state_qos('realtime')
N = len(ARM_JOINTS)


def _probe(ros, name='arm_probe'):
    """Return a node standing in for the controller: it sends commands, records the rest."""
    node = ros.add(Node(name, context=ros.context))
    out = {'states': [], 'wrench': [], 'refs': []}
    node.create_subscription(JointState, 'joint_states', out['states'].append, QOS)
    node.create_subscription(WrenchStamped, 'contact_wrench', out['wrench'].append, QOS)
    node.create_subscription(Float64MultiArray, 'controller/reference', out['refs'].append,
                             state_qos('lockstep'))
    commands = node.create_publisher(Float64MultiArray, '/effort_controller/commands',
                                     COMMAND_QOS)
    return node, commands, out


def _command(pub, values) -> None:
    pub.publish(Float64MultiArray(data=[float(v) for v in values]))


def _motor(msg) -> np.ndarray:
    return np.asarray(msg.effort[N:])


def test_lockstep_through_the_nodes_equals_the_offline_runner_bit_for_bit(tmp_path):
    """Controller, outer loop and arm in lockstep with the recorder: the bag is run_arm's.

    The first 0.1 s of the experiment's MR-FOB f_r = f_m run, and 0.2 s of one whose push
    steps at 0.04 s, turns to a sine at 0.08 s and whose surface turns stiff at 0.1 s (the
    schedule and the push through the nodes' parameters): joint states, controller states,
    ground truth equal the offline run exactly, the contact force to 1e-12 N.
    """
    base = ArmProtocol()
    short = replace(base, step_levels=(5.0, 9.0), step_duration=0.04, sine_duration=0.02,
                    sine_frequency=20.0)  # window 0.1 s: steps at 0.04 s, a sine at 0.08 s
    short = replace(short, surfaces=('soft', 'stiff'))
    for protocol, duration in ((base, 0.1), (short, 0.2)):
        controller = default_controllers(protocol.arm)[4]
        bag = tmp_path / f'bag_{duration:g}'
        run_arm_nodes(protocol, controller, bag, duration=duration, timeout=240.0)
        got = read_arm_bag(bag, protocol)
        want = run_arm(protocol, controller, duration=duration)
        assert got.t.size == want.t.size == round(duration * protocol.rate_hz)
        for name in ('tau_ref', 'tau_s', 'tau_m', 'theta', 'theta_dot', 'q', 'q_dot',
                     'tau_frc', 'tau_frc_hat', 'E_frc', 'E_MRFOB'):
            np.testing.assert_array_equal(getattr(got, name), getattr(want, name),
                                          err_msg=name)
        np.testing.assert_allclose(got.F, want.F, rtol=0, atol=1e-12)
        assert np.max(want.F) > 0.5  # the push reached the surface: a test of something
    assert 9.0 in want.f_d and want.t[-1] > 0.1  # the step at 0.04 s, the stiff window


def test_the_arm_publishes_both_sides_clamps_cuts_and_drops_bad_commands(ros):
    """JointState: q, q', tau_s = k (theta - q) and the motor side; limits, timeout, length.

    A command over tau_max on joint1 is applied at 30 N m, the others as sent; a command of
    five values is dropped (the last one stays applied); without commands the motor torque
    is 0 N m after command_timeout; a live tau_max clamps from then on.
    """
    arm = ros.add(ArmNode(context=ros.context, parameter_overrides=[
        Parameter('command_timeout', value=0.05)]))
    node, commands, out = _probe(ros)
    sent = [45.0, 1.0, -2.0, 0.5, -0.25, 0.125]
    assert ros.spin_until(lambda: (_command(commands, sent),
                                   len(out['states']) > 50 and
                                   np.allclose(_motor(out['states'][-1]), [30.0, *sent[1:]]))[-1],
                          timeout=20.0)
    m = out['states'][-1]
    assert list(m.name) == [*ARM_JOINTS, *(j + MOTOR_SUFFIX for j in ARM_JOINTS)]
    q, theta = np.asarray(m.position[:N]), np.asarray(m.position[N:])
    k = np.array([a.k for a in ArmParams().actuators])
    np.testing.assert_allclose(m.effort[:N], k * (theta - q), rtol=1e-9, atol=1e-12)
    assert np.all(np.isfinite(m.velocity))
    # A command of the wrong length: dropped, never applied; the good ones stay in force.
    # (Checked over the states, not on one: a stall of this process longer than
    # command_timeout may cut the torque to 0 in between, as it should.)
    n = len(out['states'])
    ros.spin_until(lambda: (commands.publish(Float64MultiArray(data=[7.0] * 5)), False)[-1],
                   timeout=0.02)
    assert ros.spin_until(lambda: (_command(commands, sent), len(out['states']) > n + 5 and
                                   np.allclose(_motor(out['states'][-1]),
                                               [30.0, *sent[1:]]))[-1], timeout=10.0)
    assert not any(7.0 in _motor(m) for m in out['states'][n:])
    # Lower joint2's limit live: clamped at once.
    assert arm.set_parameters([Parameter('joint2.tau_max', value=0.5)])[0].successful
    assert ros.spin_until(lambda: (_command(commands, sent),
                                   _motor(out['states'][-1])[1] == 0.5)[-1], timeout=10.0)
    # Silence: 0 N m once command_timeout has passed.
    n = len(out['states'])
    assert ros.spin_until(lambda: len(out['states']) > n + 10 and
                          not np.any(_motor(out['states'][-1])), timeout=10.0)
    stamps = [s.header.stamp.sec + s.header.stamp.nanosec * 1e-9 for s in out['states']]
    assert np.all(np.diff(stamps) > 0.0)


def test_a_live_surface_change_keeps_the_force_and_a_bad_one_is_refused(ros):
    """surface.k_e live: accepted, the contact force continuous; a negative one refused, named."""
    arm = ros.add(ArmNode(context=ros.context, parameter_overrides=[
        Parameter('surface_offset', value=0.002)]))  # pressed 2 mm in from the start
    node, commands, out = _probe(ros)
    # No commands: the arm yields and leaves the surface in a while; switch while it presses
    # (nothing spins between reading the force and the change: the same state).
    assert ros.spin_until(lambda: len(out['wrench']) > 2, timeout=20.0)
    before = arm.arm.F
    assert before > 0.1  # 2000 N/m x 2 mm = 4 N at the start
    assert arm.set_parameters([Parameter('surface.k_e', value=50000.0)])[0].successful
    assert arm.arm.surface_params.k_e == 50000.0
    assert arm.arm.F == pytest.approx(before, rel=1e-9)  # the stiffer plane takes over
    r = arm.set_parameters([Parameter('surface.k_e', value=-1.0)])[0]
    assert not r.successful and 'surface.k_e' in r.reason
    assert arm.arm.surface_params.k_e == 50000.0
    w = out['wrench'][-1].wrench.force
    normal = arm.arm.data.site_xmat[arm.arm.index.surface].reshape(3, 3)[:, 2]
    assert np.dot([w.x, w.y, w.z], normal) > 0.0  # the surface pushes the tool out


def test_the_outer_loops_reference_is_its_update_on_the_states_it_reads(ros):
    """Reference = OuterLoop.update(q, q') of the arm's states (another order, extra entries).

    Realtime: each state is answered; the push follows push.* (live: a constant 7 N). The
    JointState comes with the motor entries first, as another driver may order them.
    """
    loop_node = ros.add(OuterLoopNode(context=ros.context, parameter_overrides=[
        Parameter('push.step_levels', value=[7.0]), Parameter('push.sine_duration', value=0.0),
        Parameter('hold.K_t', value=300.0)]))
    node, _, out = _probe(ros)
    states = node.create_publisher(JointState, 'joint_states', QOS)
    rng = np.random.default_rng(5)
    q = np.asarray(ArmParams().contact_pose) + rng.normal(0.0, 0.05, N)
    q_dot = rng.normal(0.0, 0.2, N)
    names = [j + MOTOR_SUFFIX for j in ARM_JOINTS] + list(reversed(ARM_JOINTS))
    msg = JointState(name=names, position=[0.0] * N + list(q[::-1]),
                     velocity=[0.0] * N + list(q_dot[::-1]), effort=[0.0] * (2 * N))

    def send():
        msg.header.stamp = node.get_clock().now().to_msg()
        states.publish(msg)

    assert ros.spin_until(lambda: (send(), len(out['refs']) > 3)[-1], timeout=20.0)
    offline = OuterLoop(ArmParams(), HoldGains(K_t=300.0))
    offline.push(7.0)
    np.testing.assert_allclose(out['refs'][-1].data, offline.update(q, q_dot), rtol=0,
                               atol=1e-12)
    assert array_step(out['refs'][-1]) is None  # real time: no step index
    assert loop_node.set_parameters([Parameter('push.step_levels', value=[2.0])])[0].successful
    n = len(out['refs'])
    assert ros.spin_until(lambda: (send(), len(out['refs']) > n + 3)[-1], timeout=20.0)
    offline.push(2.0)
    np.testing.assert_allclose(out['refs'][-1].data, offline.update(q, q_dot), rtol=0,
                               atol=1e-12)
    for bad in ([], [3.0, -1.0]):
        r = loop_node.set_parameters([Parameter('push.step_levels', Parameter.Type.DOUBLE_ARRAY,
                                                bad)])[0]
        assert not r.successful and 'step_levels' in r.reason, r.reason
    assert loop_node.push.step_levels == (2.0,)


@pytest.mark.serial  # real time: a loaded machine pushes it off the force
def test_the_three_nodes_close_the_loop_in_real_time(ros):
    """Realtime, one process: the MR-FOB per joint makes the tool push F_d = 5 N (+-1 N).

    The first step of the experiment's push on the soft surface, held: the mean force over
    the second of wall time after the first 1.5 s (idle it settles within 0.25 s). The three
    nodes spin on one EventsExecutor, as ``compose`` and every node process run them
    (mrfob_control.ros.runner.spin_nodes): the test harness's spin_once loop needs more than
    a core for them, and beside other work the loop fell behind and the force drifted.
    """
    from mrfob_control.controller_node import ControllerNode
    from mrfob_control.ros.runner import spin_nodes

    protocol = ArmProtocol()
    params = arm_node_parameters(protocol, default_controllers(protocol.arm)[4],
                                 timing='realtime')
    params['outer_loop']['push.step_levels'] = [5.0]
    params['outer_loop']['push.sine_duration'] = 0.0
    params['arm'].pop('duration')
    built = {}
    try:
        for name, cls in (('controller', ControllerNode), ('outer_loop', OuterLoopNode),
                          ('arm', ArmNode)):
            built[name] = cls(context=ros.context, parameter_overrides=[
                Parameter(k, value=v) for k, v in params[name].items()])
        arm = built['arm']
        forces = []
        start = time.monotonic()

        def sampled_until_done() -> bool:
            forces.append((time.monotonic() - start, arm.arm.F))
            return forces[-1][0] > 2.5
        spin_nodes(list(built.values()), until=sampled_until_done, timeout_sec=0.01,
                   context=ros.context)
        ticks, steps = built['controller'].tick, arm.step
    finally:
        for node in built.values():
            node.destroy_node()
    late = [f for t, f in forces if t > 1.5]
    assert len(late) > 50 and all(math.isfinite(f) for f in late)
    assert np.mean(late) == pytest.approx(5.0, abs=1.0)
    assert ticks > 500 and steps > 500


def test_both_nodes_report_on_diagnostics(ros):
    """/diagnostics: the arm's plant status (rate, contact force) and the outer loop's."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import QoSProfile

    ros.add(ArmNode(context=ros.context))
    ros.add(OuterLoopNode(context=ros.context))
    node = ros.add(Node('diagnostics_probe', context=ros.context))
    seen = {}
    node.create_subscription(DiagnosticArray, '/diagnostics', lambda m: seen.update(
        {s.name: s for s in m.status}), QoSProfile(depth=10))
    assert ros.spin_until(lambda: {'arm: plant', 'outer_loop: outer loop'} <= set(seen) and
                          seen['outer_loop: outer loop'].message == 'running', timeout=20.0)
    plant = {kv.key: kv.value for kv in seen['arm: plant'].values}
    assert float(plant['states per second']) > 100.0
    assert float(plant['surface k_e [N/m]']) == 2000.0
    assert 'contact force [N]' in plant
    loop = {kv.key: kv.value for kv in seen['outer_loop: outer loop'].values}
    assert float(loop['push F_d [N]']) == pytest.approx(5.0)  # the first step of the push
