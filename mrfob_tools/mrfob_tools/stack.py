"""Run the actuator, environment, reference and controller nodes of a scenario in one process.

The nodes are the real ones (`mrfob_sim` actuator and environment, `mrfob_control` reference
and controller), talking over ROS topics; only their placement in one process on one
EventsExecutor is chosen here, because on a 2-core machine three processes exchanging messages
at 2 kHz cannot keep up (``benchmarks/bench_nodes.py`` measures the lockstep real-time factor).

:func:`node_parameters` maps an offline scenario (``mrfob_tools/config/scenarios/*.yaml``) and
one of its controllers to the nodes' parameters, so that a lockstep run and the offline runner
with the same split coupling compute the same numbers. ``ros2 run mrfob_tools stack`` runs it
from the command line.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
import math
import sys
import time

import numpy as np

from mrfob_tools.cli import CommandParser, report_error

__all__ = ['LockstepResult', 'controller_parameters', 'joint_node_parameters', 'main',
           'node_parameters', 'run_stack']

_BIG = 1e6  # stands in for an infinite torque limit (ROS parameters need finite ranges) [N m]


def _big_if_infinite(value: float) -> float:
    """Return ``value``, or _BIG for an infinite limit (a ROS parameter must be finite)."""
    return value if math.isfinite(value) else _BIG


def _passive(actuator, c) -> bool:
    from mrfob_control.core.passivity import guard

    if c.compensation != 'mrfob':
        return True
    return guard(actuator.J_m, actuator.k, c.J_r, c.f_r, c.omega_q).passive


def controller_parameters(c, actuator) -> dict:
    """Return the controller's parameters (one joint's) reproducing ``c`` on ``actuator``.

    ``c``: :class:`~mrfob_control.core.compensation.ControllerParams`; ``actuator``: the
    joint's :class:`~mrfob_sim.core.actuator.ActuatorParams` (the passivity guard's nominal
    J_m and k).
    """
    return {
        'mode': c.compensation, 'J_r': c.J_r,
        'f_r': c.f_r, 'omega_q': c.omega_q, 'P': c.pd.P, 'D': c.pd.D,
        'omega_d': _big_if_infinite(c.pd.omega_d), 'derivative_on': c.pd.derivative_on,
        'velocity': c.velocity,
        'omega_v': _big_if_infinite(c.velocity_params.omega_v),
        'tau_max': _big_if_infinite(c.tau_max),
        'model.f_m': c.model.f_m, 'model.f_c': c.model.f_c, 'model.f_s': c.model.f_s,
        'model.v_s': c.model.v_s, 'model.v_eps': c.model.v_eps,
        'J_m': actuator.J_m, 'k': actuator.k,
        # A scenario may study a non-passive setting on purpose (Fig. 4a): only then is the
        # controller's passivity guard overridden.
        'allow_non_passive': not _passive(actuator, c),
    }


def node_parameters(scenario, spec, *, timing: str = 'lockstep',
                    coupling: str = 'split_extrapolate', duration: float | None = None
                    ) -> dict[str, dict]:
    """Return {node name: {parameter: value}} reproducing ``spec`` of ``scenario``."""
    plant = scenario.plant
    rate_hz = 1.0 / plant.controller_period
    friction = dict(scenario.raw.get('friction', {'model': 'none'}))
    model = friction.pop('model', 'none')
    preset = friction.pop('preset', 'validation')
    actuator = {
        'timing': timing, 'rate_hz': rate_hz, 'h': plant.h, 'J_m': plant.actuator.J_m,
        'k': plant.actuator.k, 'tau_max': _big_if_infinite(plant.actuator.tau_max),
        'friction_model': model, 'friction_preset': preset, 'coupling': coupling,
        'duration': float(plant.duration if duration is None else duration),
    }
    actuator.update({'friction.' + k: float(v) for k, v in friction.items()})
    env = plant.environment
    first, rest = env.params[0], env.params[1:]
    environment = {
        'timing': timing, 'rate_hz': rate_hz, 'h': plant.h, 'k': plant.actuator.k,
        'coupling': coupling, 'damping': 'd_e', 'J_e': first.J_e, 'k_e': first.k_e,
        'd_e': first.damping,
    }
    if rest:
        environment.update({
            'schedule_t': [float(t) for t in env.times[1:]],
            'schedule_J_e': [p.J_e for p in rest], 'schedule_k_e': [p.k_e for p in rest],
            'schedule_d_e': [p.damping for p in rest]})
    controller = {'timing': timing, 'rate_hz': rate_hz,
                  **controller_parameters(spec.params, plant.actuator)}
    ref = scenario.reference
    reference = {'timing': timing, 'rate_hz': rate_hz, 'profile': ref.kind,
                 'offset': ref.offset, 'amplitude': ref.amplitude, 'frequency': ref.frequency,
                 'frequency_end': ref.frequency_end, 't_end': ref.t_end, 't_step': ref.t_step}
    if ref.table_t:
        reference.update(table_t=list(ref.table_t), table_tau_ref=list(ref.table_tau_ref))
    if timing == 'lockstep':
        # The reference answers /clock messages itself and never reads its own clock.
        controller['use_sim_time'] = True
    return {'actuator': actuator, 'environment': environment, 'controller': controller,
            'reference': reference}


def joint_node_parameters(runs: Sequence[tuple], joints: Sequence[str], *,
                          timing: str = 'lockstep', coupling: str = 'split_extrapolate',
                          duration: float | None = None) -> dict[str, dict]:
    """Node parameters of an N-joint stack in the joint_state profile: joint i runs runs[i].

    ``runs`` holds (scenario, controller spec) pairs, one per joint of ``joints``; each
    joint's parameters are those :func:`node_parameters` gives its run, named
    ``<joint>.<name>`` (plain for one joint); the node-level ones (rate, step, timing,
    duration) come from the first run and must agree. A joint of this stack computes exactly
    what the single-joint stack of its run computes.
    """
    from mrfob_control.schemas import CONTROLLER_JOINT, REFERENCE_JOINT
    from mrfob_control.schema import joint_parameter
    from mrfob_sim.schemas import ACTUATOR_JOINT, ENVIRONMENT_JOINT

    if len(runs) != len(joints) or not runs:
        msg = f'{len(runs)} runs for {len(joints)} joints'
        raise ValueError(msg)
    per_joint = {'actuator': ACTUATOR_JOINT, 'environment': ENVIRONMENT_JOINT,
                 'controller': CONTROLLER_JOINT, 'reference': REFERENCE_JOINT}
    singles = [node_parameters(sc, spec, timing=timing, coupling=coupling, duration=duration)
               for sc, spec in runs]
    out = {}
    for node, specs in per_joint.items():
        names = {s.name for s in specs}
        common = {k: v for k, v in singles[0][node].items() if k not in names}
        for single in singles[1:]:
            other = {k: v for k, v in single[node].items() if k not in names}
            if other != common:
                msg = f'{node}: the runs differ in node-level parameters ({common} / {other})'
                raise ValueError(msg)
        params = {**common, 'joints': list(joints)}
        if node != 'environment':
            params['interface'] = 'joint_state'
        for joint, single in zip(joints, singles, strict=True):
            params.update({joint_parameter(joints, joint, k): v for k, v in single[node].items()
                           if k in names})
        out[node] = params
    return out


@dataclass(frozen=True)
class LockstepResult:
    """Signals of a run, one entry per controller tick (units as in ControllerState)."""

    t: np.ndarray  # tick time [s]
    tau_ref: np.ndarray  # [N m]
    tau_e: np.ndarray  # [N m]
    tau_err: np.ndarray  # [N m]
    tau_m: np.ndarray  # [N m]
    u: np.ndarray  # [N m]
    tau_frc_hat: np.ndarray  # [N m]
    theta_dot: np.ndarray  # velocity used by the controller [rad/s]
    E_frc: np.ndarray  # friction energy at the tick (ground truth, eq. 19) [J]
    J_r: np.ndarray  # reference inertia in force [kg m^2]
    f_r: np.ndarray  # reference viscous friction in force [N m s/rad]
    omega_q: np.ndarray  # observer cut-off in force [rad/s]
    wall_time: float  # wall-clock duration of the run [s]

    @property
    def real_time_factor(self) -> float:
        """Simulated time per wall-clock time [-]."""
        if self.t.size < 2 or self.wall_time <= 0:
            return 0.0
        return float(self.t[-1] - self.t[0]) / self.wall_time


def _make_probe(node_cls, context, timing: str):
    """Build a node that collects controller_state and sim_ground_truth into lists."""
    from mrfob_interfaces.msg import ControllerState, SimGroundTruth
    from mrfob_control.ros.timing import ns_from_stamp, state_qos
    from mrfob_control.ros.wire import create_fast_subscription
    from rclpy.qos import ReliabilityPolicy

    class Probe(node_cls):
        def __init__(self):
            super().__init__('stack_probe', context=context)
            self.rows = []
            self.seen = set()
            self.energy = {}
            # Realtime publishers are best effort: a reliable reader would never match them.
            qos = state_qos('lockstep')
            if timing != 'lockstep':
                qos.reliability = ReliabilityPolicy.BEST_EFFORT
            create_fast_subscription(self, ControllerState, 'controller_state', self._on_state,
                                     qos)
            create_fast_subscription(self, SimGroundTruth, 'sim_ground_truth', self._on_truth,
                                     qos)

        def _on_state(self, m):
            stamp = ns_from_stamp(m.header.stamp)
            # A repeated stamp (the controller re-publishes its last state flagged
            # environment_lost while the actuator waits) is not a new tick.
            if stamp in self.seen:
                return
            self.seen.add(stamp)
            self.rows.append((stamp, m.tau_ref, m.tau_e, m.tau_err,
                              m.tau_m, m.u, m.tau_frc_hat, m.theta_dot, m.j_r, m.f_r,
                              m.omega_q))

        def _on_truth(self, m):
            self.energy[ns_from_stamp(m.header.stamp)] = m.e_frc

    return Probe()


def run_stack(scenario, spec, *, timing: str = 'lockstep', duration: float | None = None,
              coupling: str = 'split_extrapolate', context=None, collect: bool = True,
              extra_nodes: Callable[[object], Sequence] | None = None,
              progress: Callable[[float], None] | None = None,
              timeout: float | None = None,
              actuator_overrides: dict | None = None,
              drain: float = 0.0, params: dict | None = None) -> LockstepResult | None:
    """Build the four nodes (and a collecting probe), spin them until the run's end.

    ``params`` ({node: {parameter: value}}, e.g. :func:`joint_node_parameters`) replaces the
    parameters :func:`node_parameters` derives from ``scenario`` and ``spec``.

    ``extra_nodes(context)`` may add nodes (e.g. a recorder) to the same executor;
    ``actuator_overrides`` adds actuator parameters (e.g. ``wait_for_subscribers``); ``drain``
    [s] keeps spinning after the end so that in-flight messages reach them. In lockstep
    the run ends when the actuator reaches ``duration``; in realtime after ``duration`` [s] of
    wall time. ``timeout`` [s] of wall time aborts a stalled run with RuntimeError.
    Returns the collected signals (None with ``collect=False``).
    """
    import rclpy
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from mrfob_control.controller_node import ControllerNode
    from mrfob_control.reference_node import ReferenceNode
    from mrfob_sim.actuator_node import ActuatorNode
    from mrfob_sim.environment_node import EnvironmentNode
    from mrfob_sim.schemas import NOISE
    from mrfob_control.ros.runner import spin_nodes
    from mrfob_tools.compose import composed_defaults

    own_context = context is None
    if own_context:
        context = rclpy.Context()
        rclpy.init(context=context)
    if params is None:
        params = node_parameters(scenario, spec, timing=timing, coupling=coupling,
                                 duration=duration)
    params = {node: dict(values) for node, values in params.items()}
    params['actuator'].update(actuator_overrides or {})
    run_duration = params['actuator']['duration']

    def overrides(name):
        return [Parameter(k, value=v) for k, v in params[name].items()]

    # A noisy actuator_state is what the sensors report; the environment's physics takes the
    # exact state the actuator then publishes on sim_coupling (see actuator_node).
    noisy = any(v > 0.0 for k, v in params['actuator'].items()
                if k.split('.')[-2:] in (['noise', n] for n in NOISE))
    joints = params['actuator'].get('joints', ['joint1'])
    env_args = None
    if noisy:
        env_args = ['--ros-args']
        for j in joints:
            prefix = '' if len(joints) == 1 else f'{j}/'
            env_args += ['-r', f'{prefix}actuator_state:={prefix}sim_coupling']

    nodes = []
    try:
        probe = _make_probe(Node, context, timing) if collect else None
        nodes = [n for n in [probe] if n is not None]
        nodes += list(extra_nodes(context)) if extra_nodes else []
        # Subscribers first, the actuator (which starts the run) last.
        controller = ControllerNode(context=context, parameter_overrides=overrides('controller'),
                                    defaults=composed_defaults(('controller', 'actuator'))[
                                        'controller'])
        nodes += [controller,
                  ReferenceNode(context=context, parameter_overrides=overrides('reference')),
                  EnvironmentNode(context=context, cli_args=env_args,
                                  parameter_overrides=overrides('environment'))]
        actuator = ActuatorNode(context=context, parameter_overrides=overrides('actuator'))
        nodes.append(actuator)
        start = time.monotonic()
        last_report = [start]
        drain_until = []  # wall time until which in-flight messages are still delivered

        def done() -> bool:
            now = time.monotonic()
            if progress and now - last_report[0] > 1.0:
                last_report[0] = now
                progress(actuator.step * actuator.period)
            if timeout is not None and now - start > timeout:
                msg = (f'stack run stalled: t = {actuator.step * actuator.period:.4f} s of '
                       f'{run_duration} s after {timeout} s wall time')
                raise RuntimeError(msg)
            if timing == 'lockstep':
                # The controller's last tick comes after the actuator finished; then spin a
                # little longer so that other subscribers (a recorder) get the last messages.
                finished = (actuator.finished and controller.last_step >= actuator.step
                            and (probe is None or len(probe.rows) > actuator.step))
            else:
                finished = now - start >= run_duration
            if finished and not drain_until:
                drain_until.append(now + drain)
            return finished and now >= drain_until[0]

        # batch 16: the context's lock and done() once per ~period of events, not four times
        # (Context.ok was 4 % of a lockstep run under py-spy); the end is seen <= 16 events late.
        spin_nodes(nodes, until=done, timeout_sec=0.01, context=context)
        wall = time.monotonic() - start
        if probe is None:
            return None
        rows = np.array(sorted(probe.rows), dtype=float).reshape(-1, 11)
        stamps = rows[:, 0].astype(np.int64)
        energy = np.array([probe.energy.get(int(s), np.nan) for s in stamps])
        return LockstepResult(t=stamps * 1e-9, tau_ref=rows[:, 1], tau_e=rows[:, 2],
                              tau_err=rows[:, 3], tau_m=rows[:, 4], u=rows[:, 5],
                              tau_frc_hat=rows[:, 6], theta_dot=rows[:, 7], E_frc=energy,
                              J_r=rows[:, 8], f_r=rows[:, 9], omega_q=rows[:, 10],
                              wall_time=wall)
    finally:
        for node in nodes:
            node.destroy_node()
        if own_context:
            rclpy.try_shutdown(context=context)



def run_recorded(scenario, spec, bag, *, actuator_overrides: dict, timeout: float,
                 duration: float | None = None,
                 progress: Callable[[float], None] | None = None) -> str:
    """Run :func:`run_stack` in lockstep with the recorder writing MCAP ``bag``.

    The recorder runs on simulation time in the stack's context, so the bag holds every step;
    returns the recorder's summary line. Used by the experiment and the identification
    protocol.
    """
    from rclpy.parameter import Parameter

    from mrfob_tools.bag import BagWriter
    from mrfob_tools.record_node import RecordNode

    writer = BagWriter(bag, storage='mcap')
    writer.open()
    recorders = []

    def extra(context):
        recorders.append(RecordNode(writer, context=context, parameter_overrides=[
            Parameter('use_sim_time', value=True)]))
        return recorders

    try:
        run_stack(scenario, spec, extra_nodes=extra, collect=False, duration=duration,
                  actuator_overrides=actuator_overrides, progress=progress, timeout=timeout,
                  drain=0.3)
    finally:
        for recorder in recorders:
            recorder.close()
    return recorders[0].summary().splitlines()[0]

def main(argv: Sequence[str] | None = None) -> int:
    """``ros2 run mrfob_tools stack``: one scenario controller through the ROS nodes."""
    from mrfob_tools.offline.scenario import available_scenarios, load_scenario

    parser = CommandParser(
        prog='stack', description='Run the actuator, environment, reference and controller '
        'nodes of a scenario in one process (lockstep: simulation time, exact and repeatable).')
    parser.add_argument('--scenario', default='fig7',
                        help=f'scenario name ({", ".join(available_scenarios())}) or YAML path')
    parser.add_argument('--controller', type=int, default=0,
                        help='index of the controller in the scenario (0-based)')
    parser.add_argument('--timing', choices=('lockstep', 'realtime'), default='lockstep',
                        help='lockstep: simulation time, each tick waits for its inputs; '
                        'realtime: wall-clock timers')
    parser.add_argument('--duration', type=float, default=None,
                        help='simulated (lockstep) or wall (realtime) time [s]; default: the '
                        "scenario's")
    args = parser.parse_args(argv)
    try:
        scenario = load_scenario(args.scenario)
        if not 0 <= args.controller < len(scenario.controllers):
            msg = (f'--controller {args.controller}: the scenario has '
                   f'{len(scenario.controllers)} controllers')
            raise ValueError(msg)
        if args.duration is not None and not (math.isfinite(args.duration)
                                              and args.duration > 0):
            msg = f'--duration {args.duration} must be > 0'
            raise ValueError(msg)
    except ValueError as exc:
        return report_error('stack', exc, 2)
    spec = scenario.controllers[args.controller]
    print(f'{scenario.name}: {spec.label} ({args.timing})', file=sys.stderr)
    result = run_stack(scenario, spec, timing=args.timing, duration=args.duration,
                       progress=lambda t: print(f'  t = {t:.2f} s', file=sys.stderr))
    rmse = float(np.sqrt(np.mean(result.tau_err**2)))
    print(f'ticks: {len(result.t)}, RMSE tau_err = {rmse:.6g} N m, '
          f'real-time factor = {result.real_time_factor:.2f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())

