"""Scenario files (YAML, data not code) -> plant, reference and controllers; run them.

A scenario file (``mrfob_tools/config/scenarios/<name>.yaml``) holds: ``duration`` [s],
``plant_dt`` [s] (RK4 step), ``controller_rate`` [Hz], ``coupling``, ``velocity``
('given'/'estimated'), ``actuator`` {J_m, k, tau_max}, ``friction`` {model, preset, overrides},
``environment`` (list of {t, J_e, k_e, d_e or zeta}), ``reference`` (a
:class:`~mrfob_control.core.reference.ReferenceProfile` mapping), ``pd`` {P, D, omega_d,
derivative_on},
``controllers`` (list of {label, compensation, J_r, f_r, omega_q [rad/s], model_preset,
paper_rmse}), ``metrics`` {windows, step, settle_band, steady_fraction, min_segment},
``figure`` and optional ``compare_couplings``. omega_q and omega_d are in rad/s.
"""

from __future__ import annotations

from collections.abc import Mapping
import dataclasses
from dataclasses import dataclass, field
import math
from pathlib import Path
from typing import Any

import yaml

from mrfob_control.core.compensation import ControllerParams
from mrfob_control.core.pd import PDParams
from mrfob_control.core.reference import ReferenceProfile
from mrfob_control.core.velocity import VelocityParams
from mrfob_sim.core.actuator import ActuatorParams
from mrfob_sim.core.environment import EnvironmentSchedule
from mrfob_control.core.friction import friction_from_preset
from mrfob_sim.core.integrator import DEFAULT_DT
from mrfob_tools.offline.runner import OfflineResult, PlantSetup, simulate

__all__ = ['ControllerSpec', 'Scenario', 'available_scenarios', 'load_scenario',
           'run_scenario', 'scenario_dir', 'with_derivative_on']

_SOURCE_DIR = Path(__file__).resolve().parents[2] / 'config' / 'scenarios'


def scenario_dir() -> Path:
    """Return the folder of the scenario files.

    The source tree's ``mrfob_tools/config/scenarios`` when running from a checkout, else the
    installed ``share/mrfob_tools/config/scenarios`` found through ament_index.
    """
    if _SOURCE_DIR.is_dir():
        return _SOURCE_DIR
    try:
        from ament_index_python.packages import get_package_share_directory
        share = Path(get_package_share_directory('mrfob_tools')) / 'config' / 'scenarios'
        if share.is_dir():
            return share
    except (ImportError, LookupError):
        pass
    return _SOURCE_DIR


def available_scenarios() -> list[str]:
    """Return the names (file stems) of the scenario files, sorted."""
    return sorted(p.stem for p in scenario_dir().glob('*.yaml'))


@dataclass(frozen=True)
class ControllerSpec:
    """One controller of a scenario: its label, parameters and the paper's RMSE if stated."""

    label: str
    params: ControllerParams
    paper_rmse: float | None = None  # tau_err RMSE the paper reports [N m]


@dataclass(frozen=True)
class Scenario:
    """A parsed scenario file."""

    name: str
    title: str
    plant: PlantSetup
    reference: ReferenceProfile
    controllers: tuple[ControllerSpec, ...]
    figure: str
    metrics: Mapping[str, Any] = field(default_factory=dict)
    compare_couplings: tuple[str, ...] = ()
    raw: Mapping[str, Any] = field(default_factory=dict)


_TOP_KEYS = {'name', 'title', 'description', 'duration', 'plant_dt', 'controller_rate',
             'coupling', 'delay', 'velocity', 'velocity_omega', 'actuator', 'friction',
             'environment', 'reference', 'pd', 'controllers', 'metrics', 'figure',
             'compare_couplings'}
_CTRL_KEYS = {'label', 'compensation', 'J_r', 'f_r', 'omega_q', 'model_preset', 'paper_rmse',
              'tau_max'}


def _fail(where: str, what: str) -> None:
    msg = f'{where}: {what}'
    raise ValueError(msg)


def _controller(d: Mapping[str, Any], pd: PDParams, velocity: str, vel: VelocityParams,
                where: str) -> ControllerSpec:
    unknown = sorted(set(d) - _CTRL_KEYS)
    if unknown:
        _fail(where, f'unknown controller field(s) {", ".join(unknown)}')
    if 'label' not in d or 'compensation' not in d:
        _fail(where, 'each controller needs label and compensation')
    kwargs: dict[str, Any] = {'compensation': d['compensation'], 'pd': pd,
                              'velocity': velocity, 'velocity_params': vel}
    for key in ('J_r', 'f_r', 'omega_q', 'tau_max'):
        if key in d:
            kwargs[key] = float(d[key])
    kwargs['model'] = friction_from_preset('stribeck', d.get('model_preset', 'validation'))
    paper = d.get('paper_rmse')
    return ControllerSpec(str(d['label']), ControllerParams(**kwargs),
                          None if paper is None else float(paper))


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a scenario by name (file stem in :func:`scenario_dir`) or by path; validate it."""
    path = Path(name_or_path)
    if path.suffix != '.yaml':
        path = scenario_dir() / f'{name_or_path}.yaml'
    if not path.is_file():
        msg = f'unknown scenario {str(name_or_path)!r} (available: ' \
              f'{", ".join(available_scenarios())})'
        raise ValueError(msg)
    with path.open(encoding='utf-8') as f:
        d = yaml.safe_load(f)
    where = path.name
    if not isinstance(d, dict):
        _fail(where, 'a scenario file must be a mapping')
    unknown = sorted(set(d) - _TOP_KEYS)
    if unknown:
        _fail(where, f'unknown field(s) {", ".join(unknown)}')
    try:
        actuator = ActuatorParams(**{k: float(v) for k, v in d.get('actuator', {}).items()})
        fr = dict(d.get('friction', {'model': 'none'}))
        model = fr.pop('model', 'none')
        preset = fr.pop('preset', 'validation')
        friction = friction_from_preset(model, preset, **{k: float(v) for k, v in fr.items()})
        env = EnvironmentSchedule.from_list(d['environment'])
        rate = float(d['controller_rate'])
        if not (math.isfinite(rate) and rate > 0.0):
            _fail(where, f'controller_rate = {rate} Hz must be > 0')
        plant = PlantSetup(actuator=actuator, friction=friction, environment=env,
                           duration=float(d['duration']), controller_period=1.0 / rate,
                           h=float(d.get('plant_dt', DEFAULT_DT)),
                           coupling=str(d.get('coupling', 'monolithic')),
                           delay=bool(d.get('delay', False)),
                           velocity_given=str(d.get('velocity', 'given')) == 'given')
        reference = ReferenceProfile.from_dict(d['reference'])
        pd = PDParams(**{k: str(v) if k == 'derivative_on' else float(v)
                         for k, v in d.get('pd', {}).items()})
        vel = VelocityParams(**({'omega_v': float(d['velocity_omega'])}
                                if 'velocity_omega' in d else {}))
        velocity = str(d.get('velocity', 'given'))
        controllers = tuple(_controller(c, pd, velocity, vel, where)
                            for c in d['controllers'])
    except KeyError as exc:
        msg = f'{where}: missing field {exc.args[0]!r}'
        raise ValueError(msg) from exc
    except (TypeError, ValueError) as exc:
        msg = f'{where}: {exc}'
        raise ValueError(msg) from exc
    if not controllers:
        _fail(where, 'at least one controller is needed')
    return Scenario(name=str(d.get('name', path.stem)), title=str(d.get('title', path.stem)),
                    plant=plant, reference=reference, controllers=controllers,
                    figure=str(d.get('figure', 'none')), metrics=d.get('metrics', {}) or {},
                    compare_couplings=tuple(d.get('compare_couplings', ()) or ()), raw=d)


def with_derivative_on(scenario: Scenario, form: str | None) -> Scenario:
    """Return ``scenario`` with every controller's PD derivative on ``form`` (None: as is).

    ``form`` is one of :data:`~mrfob_control.core.pd.DERIVATIVE_ON`; the title says which
    when it differs from the file's.
    """
    if form is None:
        return scenario
    controllers = tuple(dataclasses.replace(c, params=dataclasses.replace(
        c.params, pd=dataclasses.replace(c.params.pd, derivative_on=form)))
        for c in scenario.controllers)
    title = scenario.title
    if any(c.params.pd.derivative_on != form for c in scenario.controllers):
        title = f'{title} (D on the {form})'
    return dataclasses.replace(scenario, controllers=controllers, title=title)


def run_scenario(scenario: Scenario, coupling: str | None = None) -> list[OfflineResult]:
    """Simulate every controller of ``scenario``; return one result per controller."""
    plant = scenario.plant
    if coupling is not None:
        plant = PlantSetup(**{**plant.__dict__, 'coupling': coupling})
    return [simulate(plant, c.params, scenario.reference, label=c.label)
            for c in scenario.controllers]
