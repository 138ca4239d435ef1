"""``experiment --protocol identification --out DIR``: the identification run through the nodes.

The excitation of :mod:`.excitation` (constant-velocity plateaus over a log range of speeds in
both directions, speed steps and reversals, slow reversals) is played by the reference node as
a ``table`` profile; the controller is the paper's PD (P = 5, D = 0: no derivative kick on the
noisy tau_e) with the MR-FOB (J_r = 1.5 times a nominal J_m, an upper bound the user knows from
the data sheet; f_r = 0; omega_q = 2 pi 20 rad/s); the environment renders a damper
(J_e = 1e-3 kg m^2, d_e = 1 N m s/rad, k_e = 0). In simulation the four nodes run in lockstep in
one process (:func:`mrfob_tools.stack.run_stack`) while the recorder writes a bag.

The simulated actuator has the friction of Table I's validation column unless
``--actuator-params FILE`` (a ROS params file, ``actuator: ros__parameters: {friction_model:
..., friction_preset: ..., friction.f_c: ..., J_m: ...}``) gives another, so that an
identification can be checked against a known truth. Its sensors are noisy unless
``--no-noise``: 1e-4 rad on theta, 2e-3 rad/s on theta', 5e-3 N m on tau_e
(:mod:`mrfob_sim.core.sensor_noise`; the applied tau_m is the drive's command and exact).

Writes DIR (replaced; written to a temporary sibling folder and moved, so nothing is left
half-way): ``protocol.yaml`` (the params file of reference, controller and environment -- what
a hardware run needs -- and of the simulated actuator), ``bag/`` (the recording) and
``protocol.md`` (what ran). Then: ``ros2 run mrfob_tools identify DIR/bag --out DIR2``.
On hardware: start the actuator driver and the environment (or a damper), then
``ros2 run mrfob_control controller --ros-args --params-file DIR/protocol.yaml``, the same for
``reference`` (last: its table starts at its first tick), and ``ros2 run mrfob_tools record``.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
import math
from pathlib import Path
import shutil
import sys
import tempfile
import time

import yaml

from mrfob_tools.identification.errors import IdentificationError
from mrfob_tools.identification.excitation import COMPRESSED, ExcitationParams, \
    reference_profile, speed_levels

__all__ = ['DEFAULT_NOISE', 'load_actuator_params', 'main', 'protocol_scenario',
           'run_protocol']

DEFAULT_NOISE = {'noise.theta': 1e-4, 'noise.theta_dot': 2e-3, 'noise.tau_e': 5e-3}
J_R_FACTOR = 1.5  # J_r / nominal J_m of the protocol's MR-FOB [-]
OMEGA_Q = 2.0 * math.pi * 20.0  # protocol's MR-FOB cut-off [rad/s] (Table I validation)
P_GAIN, D_GAIN = 5.0, 0.0  # protocol's PD gains [-], [s]
_PER_RUN = ('timing', 'use_sim_time', 'duration')  # set by the run, not the protocol file


def load_actuator_params(path: Path | str) -> dict:
    """Read ``actuator: ros__parameters: {...}`` of a ROS params file and check every value.

    Each value must be a parameter of the actuator node's schema and satisfy its rule; an
    explicit NaN is refused (leave a ``friction.*`` key out to take the preset's value); the
    friction model must build. Raises IdentificationError (one line) otherwise.
    """
    from mrfob_control.core.friction import friction_from_preset
    from mrfob_sim.schemas import ACTUATOR, FRICTION_OVERRIDES

    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text(encoding='utf-8'))
    except (OSError, yaml.YAMLError) as exc:
        msg = f'{path}: cannot read a params file ({str(exc).splitlines()[0]})'
        raise IdentificationError(msg) from None
    node = (data or {}).get('actuator', (data or {}).get('/actuator')) \
        if isinstance(data, dict) else None
    if not isinstance(node, dict) or not isinstance(node.get('ros__parameters'), dict):
        msg = f'{path}: no "actuator: ros__parameters:" mapping'
        raise IdentificationError(msg)
    params = node['ros__parameters']
    for name, value in params.items():
        if name not in ACTUATOR:
            msg = f'{path}: actuator has no parameter {name!r}'
            raise IdentificationError(msg)
        if isinstance(value, float) and math.isnan(value):
            msg = f'{path}: {name} = NaN (leave it out to take the preset value)'
            raise IdentificationError(msg)
        why = ACTUATOR[name].check(value)
        if why:
            msg = f'{path}: {why}'
            raise IdentificationError(msg)
    try:
        friction_from_preset(params.get('friction_model', 'stribeck'),
                             params.get('friction_preset', 'validation'),
                             **{n: float(params[f'friction.{n}']) for n in FRICTION_OVERRIDES
                                if f'friction.{n}' in params})
    except ValueError as exc:
        msg = f'{path}: {exc}'
        raise IdentificationError(msg) from None
    return {k: (float(v) if isinstance(v, int) and ACTUATOR[k].type == 'double' else v)
            for k, v in params.items()}


def protocol_scenario(excitation: ExcitationParams, *, rate_hz: float = 2000.0,
                      J_m_nominal: float = 0.14):
    """Return the protocol as a scenario (plant, reference, one controller) for the nodes."""
    from mrfob_control.core.compensation import ControllerParams
    from mrfob_control.core.friction import friction_from_preset
    from mrfob_control.core.pd import PDParams
    from mrfob_sim.core.actuator import ActuatorParams
    from mrfob_sim.core.environment import EnvironmentParams, EnvironmentSchedule
    from mrfob_tools.offline.runner import PlantSetup
    from mrfob_tools.offline.scenario import ControllerSpec, Scenario

    plant = PlantSetup(
        actuator=ActuatorParams(J_m=J_m_nominal, tau_max=50.0),
        friction=friction_from_preset('stribeck', 'validation'),
        environment=EnvironmentSchedule.constant(EnvironmentParams(
            J_e=excitation.J_e, k_e=0.0, d_e=excitation.d_e)),
        duration=excitation.duration, controller_period=1.0 / rate_hz,
        coupling='split_extrapolate')
    spec = ControllerSpec('PD + MR-FOB, identification protocol', ControllerParams(
        compensation='mrfob', pd=PDParams(P=P_GAIN, D=D_GAIN), J_r=J_R_FACTOR * J_m_nominal,
        f_r=0.0, omega_q=OMEGA_Q, tau_max=50.0))
    return Scenario(name='identification', title='Identification protocol', plant=plant,
                    reference=reference_profile(excitation), controllers=(spec,),
                    figure='none', raw={'friction': {'model': 'stribeck',
                                                     'preset': 'validation'}})


def _params_file(params: dict[str, dict]) -> str:
    lines = ['# Identification protocol: written by `ros2 run mrfob_tools experiment --protocol',
             '# identification`. reference, controller, environment: what a run on hardware',
             '# needs (start the reference last); actuator: the simulated actuator of this run.']
    body = {node: {'ros__parameters': {k: v for k, v in values.items() if k not in _PER_RUN}}
            for node, values in params.items()}
    return '\n'.join(lines) + '\n' + yaml.safe_dump(body, sort_keys=False, width=99)


FULL = ExcitationParams()  # the full protocol


def run_protocol(out: Path, *, excitation: ExcitationParams = FULL,
                 actuator_params: dict | None = None, noise: dict | None = None,
                 rate_hz: float = 2000.0, J_m_nominal: float = 0.14, seed: int = 0,
                 log: Callable[[str], None] = print) -> Path:
    """Run the protocol in lockstep, record it; return the bag path (``out``/bag)."""
    from mrfob_tools.stack import node_parameters, run_recorded

    scenario = protocol_scenario(excitation, rate_hz=rate_hz, J_m_nominal=J_m_nominal)
    spec = scenario.controllers[0]
    noise = dict(DEFAULT_NOISE if noise is None else noise)
    if noise:
        noise['noise.seed'] = int(seed)
    actuator = {**(actuator_params or {}), **noise}
    params = node_parameters(scenario, spec, timing='realtime')
    params['actuator'].update(actuator)
    # actuator_state's subscribers: controller and recorder (the environment shares the
    # actuator's process, coupled in memory: mrfob_sim.plant_link).
    run_overrides = {**actuator, 'wait_for_subscribers': 2,
                     'start_delay': 0.5, 'lockstep_timeout': 60.0}
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f'.{out.name}.', suffix='.partial', dir=out.parent))
    try:
        (tmp / 'protocol.yaml').write_text(_params_file(params), encoding='utf-8')
        log(f'identification protocol: {excitation.duration:.1f} s simulated at {rate_hz:g} Hz, '
            'lockstep, recording')
        t0 = time.monotonic()
        summary = run_recorded(scenario, spec, tmp / 'bag', actuator_overrides=run_overrides,
                               progress=lambda t: log(f'    t = {t:5.1f} s'), timeout=1800.0)
        wall = time.monotonic() - t0
        log('    ' + summary)
        speeds = ', '.join(f'{v:.3g}' for v in speed_levels(excitation))
        text = '\n'.join([
            '# Identification protocol (through the nodes, lockstep)', '',
            f'{excitation.duration:.2f} s simulated at {rate_hz:g} Hz in {wall:.0f} s wall time. '
            'Bag: `bag/`; parameters of every node: `protocol.yaml`.', '',
            f'- environment: damper d_e = {excitation.d_e:g} N m s/rad, J_e = '
            f'{excitation.J_e:g} kg m^2, k_e = 0',
            f'- plateau speeds [rad/s], each +v then -v, fastest first: {speeds}; '
            f'{excitation.hold:g} s each',
            f'- controller: PD (P = {P_GAIN:g}, D = {D_GAIN:g} s) + MR-FOB, J_r = '
            f'{J_R_FACTOR:g} x {J_m_nominal:g} kg m^2, f_r = 0, omega_q = {OMEGA_Q:.2f} rad/s',
            '- measurement noise (std): ' + (', '.join(f'{k} = {v:g}' for k, v in noise.items()
                                                     if k != 'noise.seed') or 'none'),
            '- simulated actuator: ' + (', '.join(f'{k} = {v}' for k, v in
                                                 (actuator_params or {}).items())
                                        or 'Table I validation column (eq. 21)'),
            '', 'Next: `ros2 run mrfob_tools identify bag --out identification`', ''])
        (tmp / 'protocol.md').write_text(text, encoding='utf-8')
        if out.exists():
            shutil.rmtree(out)
        tmp.replace(out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return out / 'bag'


def main(argv: Sequence[str] | None = None) -> int:
    """Command line of ``experiment --protocol identification`` (see the module docstring)."""
    parser = argparse.ArgumentParser(
        prog='experiment --protocol identification',
        description='Record the identification protocol through the nodes (lockstep).')
    parser.add_argument('--out', type=Path, default=Path('reports/identification_run'),
                        help='output folder, replaced if it exists (default: %(default)s)')
    parser.add_argument('--actuator-params', type=Path, default=None, metavar='FILE',
                        help='ROS params file of the simulated actuator (its friction, J_m)')
    parser.add_argument('--no-noise', action='store_true', help='exact sensors')
    parser.add_argument('--seed', type=int, default=0, help='noise seed (default 0)')
    parser.add_argument('--compressed', action='store_true',
                        help=f'short protocol ({COMPRESSED.duration:.0f} s instead of '
                        f'{FULL.duration:.0f} s), e.g. for tests')
    parser.add_argument('--rate_hz', '--rate-hz', dest='rate_hz', type=float, default=2000.0,
                        help='controller and actuator rate [Hz] (default 2000)')
    parser.add_argument('--J_m_nominal', '--nominal-J-m', dest='J_m_nominal', type=float,
                        default=0.14,
                        help='upper bound of J_m the MR-FOB is set for, J_r = 1.5 x it '
                        '[kg m^2] (default 0.14, Table I)')
    parser.add_argument('--protocol', default='identification', help=argparse.SUPPRESS)
    args = parser.parse_args(argv)

    def log(message: str) -> None:
        print(message, file=sys.stderr, flush=True)

    try:
        for name in ('rate_hz', 'J_m_nominal'):
            value = getattr(args, name)
            if not (math.isfinite(value) and value > 0.0):
                msg = f'--{name.replace("_", "-")} {value} must be > 0'
                raise IdentificationError(msg)
        params = load_actuator_params(args.actuator_params) if args.actuator_params else None
        bag = run_protocol(args.out, excitation=COMPRESSED if args.compressed
                           else FULL, actuator_params=params,
                           noise={} if args.no_noise else None, rate_hz=args.rate_hz,
                           J_m_nominal=args.J_m_nominal, seed=args.seed, log=log)
    except (IdentificationError, ValueError) as exc:
        print(f'experiment: error: {exc}', file=sys.stderr)
        return 2
    print((args.out / 'protocol.md').read_text(encoding='utf-8').rstrip())
    print(f'\nbag: {bag.resolve()}')
    return 0
