"""What is tuned, on what: the identified actuator, an environment, a protocol, a rate, a grid.

Inputs (each checked; an :class:`TuneError` names the first bad value):

- ``friction.yaml`` of ``identify``: the actuator section (friction_model, friction.*, J_m) is
  the plant the sweep simulates; the controller section's J_m is the nominal inertia of the
  passivity checks, its model.f_m the viscous friction f_m of the paper's f_r = f_m;
- the environment: ``soft`` (Fig. 7: J_e = 0.001 kg m^2, k_e = 5 N m/rad, critically damped),
  ``stiff`` (J_e = 1, k_e = 100, critically damped) or a YAML file with J_e, k_e and d_e or
  zeta (a mapping, or a list of them with switch times ``t``); default: the protocol's own
  (Fig. 7: soft, then stiff at 15 s);
- the protocol: ``fig7`` or a scenario file (``mrfob_tools/config/scenarios``): reference,
  duration, PD gains;
- the controller rate [Hz] (a multiple of the plant's RK4 step), k [N m/rad];
- the grid: J_r / J_m, f_r / f_m (f_r in N m s/rad when f_m = 0) and omega_q [Hz] ranges,
  log-spaced for J_r and omega_q, linear for f_r. The paper's setting (J_r = 1.1 J_m,
  f_r = f_m, omega_q = 2 pi 20 rad/s) is always added.
"""

from __future__ import annotations

from collections.abc import Sequence
import dataclasses
from dataclasses import dataclass
import math
from pathlib import Path

import numpy as np
import yaml

from mrfob_control.core.friction import friction_from_preset
from mrfob_control.core.pd import PDParams
from mrfob_control.core.reference import ReferenceProfile
from mrfob_control.core.table_i import J_R_OVER_J_M, TABLE_I
from mrfob_sim.core.actuator import ActuatorParams
from mrfob_sim.core.environment import EnvironmentSchedule
from mrfob_tools.offline.runner import PlantSetup

__all__ = ['PAPER_OMEGA_Q', 'SweepGrid', 'TuneError', 'TuneProblem', 'build_problem',
           'load_friction']

PAPER_OMEGA_Q = TABLE_I['validation']['omega_q']  # 2 pi 20 rad/s
ENVIRONMENTS = {'soft': {'J_e': 0.001, 'k_e': 5.0, 'zeta': 1.0},
                'stiff': {'J_e': 1.0, 'k_e': 100.0, 'zeta': 1.0}}


class TuneError(ValueError):
    """A bad input of the tuning (one line naming it); the command line exits 2."""


@dataclass(frozen=True)
class SweepGrid:
    """Ranges of the sweep: (low, high, count) of J_r / J_m, f_r / f_m and omega_q [Hz]."""

    J_r: tuple[float, float, int] = (1.06, 3.0, 10)  # J_r / J_m [-], log-spaced
    f_r: tuple[float, float, int] = (0.0, 2.0, 10)  # f_r / f_m [-] (N m s/rad if f_m = 0)
    omega_q_hz: tuple[float, float, int] = (5.0, 100.0, 10)  # omega_q / 2 pi [Hz], log

    def __post_init__(self) -> None:
        """Check every range: finite, low <= high, count >= 1, J_r, omega_q > 0, f_r >= 0."""
        for name in ('J_r', 'f_r', 'omega_q_hz'):
            lo, hi, n = getattr(self, name)
            if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi or int(n) != n \
                    or n < 1 or (n == 1 and lo != hi):
                msg = f'{name} range {lo:g} .. {hi:g} in {n} points is not a range'
                raise TuneError(msg)
            if lo < 0.0 or (name != 'f_r' and lo <= 0.0):
                msg = f'{name} range starts at {lo:g}: must be {">=" if name == "f_r" else ">"} 0'
                raise TuneError(msg)

    @property
    def size(self) -> int:
        """Number of grid settings."""
        return int(self.J_r[2] * self.f_r[2] * self.omega_q_hz[2])

    def axes(self, J_m: float, f_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return the values of J_r [kg m^2], f_r [N m s/rad], omega_q [rad/s]."""
        lo, hi, n = self.J_r
        J_r = J_m * np.geomspace(lo, hi, int(n))
        lo, hi, n = self.f_r
        f_r = np.linspace(lo, hi, int(n)) * (f_m if f_m > 0.0 else 1.0)
        lo, hi, n = self.omega_q_hz
        return J_r, f_r, 2.0 * math.pi * np.geomspace(lo, hi, int(n))


@dataclass(frozen=True)
class TuneProblem:
    """The identified actuator in its environment under a protocol, and the grid to sweep."""

    plant: PlantSetup  # the simulated plant (identified friction and J_m)
    reference: ReferenceProfile
    pd: PDParams
    J_m: float  # nominal actuator inertia of the passivity checks [kg m^2]
    k: float  # series stiffness [N m/rad]
    f_m: float  # identified viscous friction [N m s/rad]
    model: object  # StribeckFriction of the controller section (for mode: model)
    grid: SweepGrid
    margin: float  # passivity margin m: J_r in [(1 + m) lo, hi / (1 + m)] [-]
    protocol: str
    environment: str
    min_step: float = 0.1  # shortest reference step for the step metrics [s]
    steady_fraction: float = 0.2  # static error over this last share of a step [-]

    @property
    def period(self) -> float:
        """Controller period T [s]."""
        return self.plant.controller_period

    def settings(self) -> tuple[np.ndarray, int]:
        """Return (n x 3 array of J_r, f_r, omega_q; index of the paper's setting)."""
        J_r, f_r, wq = self.grid.axes(self.J_m, self.f_m)
        grid = np.array(np.meshgrid(J_r, f_r, wq, indexing='ij')).reshape(3, -1).T
        paper = np.array([[J_R_OVER_J_M * self.J_m, self.f_m, PAPER_OMEGA_Q]])
        return np.ascontiguousarray(np.vstack([grid, paper])), grid.shape[0]


def _read_yaml(path: Path, what: str):
    try:
        return yaml.safe_load(Path(path).read_text(encoding='utf-8'))
    except (OSError, yaml.YAMLError) as exc:
        msg = f'{path}: cannot read the {what} ({str(exc).splitlines()[0]})'
        raise TuneError(msg) from None


def _number(path, name, value, *, positive=False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or value < 0.0 or (positive and value == 0.0):
        msg = f'{path}: {name} = {value!r} must be a finite number {">" if positive else ">="} 0'
        raise TuneError(msg)
    return float(value)


def load_friction(path: Path | str) -> dict:
    """Read friction.yaml; return J_m, f_m, the plant's friction object and the model."""
    data = _read_yaml(Path(path), 'friction file')
    try:
        ctl = data['controller']['ros__parameters']
        act = data['actuator']['ros__parameters']
    except (KeyError, TypeError):
        msg = f'{path}: needs controller: and actuator: ros__parameters (identify writes them)'
        raise TuneError(msg) from None
    J_m = _number(path, 'controller J_m', ctl.get('J_m'), positive=True)
    f_m = _number(path, 'controller model.f_m', ctl.get('model.f_m'))
    overrides = {}
    for key, value in act.items():
        if key.startswith('friction.'):
            overrides[key.removeprefix('friction.')] = _number(path, key, value)
    try:
        friction = friction_from_preset(str(act.get('friction_model', 'stribeck')),
                                        str(act.get('friction_preset', 'validation')),
                                        **overrides)
        model = friction_from_preset('stribeck', 'validation', **{
            n: _number(path, f'model.{n}', ctl[f'model.{n}'], positive=(n == 'v_s'))
            for n in ('f_m', 'f_c', 'f_s', 'v_s') if f'model.{n}' in ctl})
    except ValueError as exc:
        msg = f'{path}: {exc}'
        raise TuneError(msg) from None
    J_m_plant = _number(path, 'actuator J_m', act.get('J_m', J_m), positive=True)
    return {'J_m': J_m, 'f_m': f_m, 'friction': friction, 'model': model,
            'J_m_plant': J_m_plant}


def _environment(spec: str | None, default: EnvironmentSchedule) -> tuple[EnvironmentSchedule,
                                                                            str]:
    if spec is None:
        return default, "the protocol's"
    if spec in ENVIRONMENTS:
        return EnvironmentSchedule.from_list([ENVIRONMENTS[spec]]), spec
    data = _read_yaml(Path(spec), 'environment file')
    items = data if isinstance(data, list) else [data]
    try:
        return EnvironmentSchedule.from_list(items), str(spec)
    except (TypeError, ValueError, AttributeError) as exc:
        msg = f'{spec}: not an environment (J_e, k_e, d_e or zeta): {exc}'
        raise TuneError(msg) from None


def build_problem(friction: Path | str, *, environment: str | None = None,
                  protocol: str = 'fig7', rate_hz: float = 2000.0, k: float = 58.0,
                  grid: SweepGrid | None = None, margin: float = 0.05) -> TuneProblem:
    """Assemble the tuning problem from the files and options (module docstring)."""
    from mrfob_tools.offline.scenario import load_scenario

    fr = load_friction(friction)
    for name, value in (('rate_hz', rate_hz), ('k', k)):
        if not (math.isfinite(value) and value > 0.0):
            msg = f'{name} = {value} must be > 0'
            raise TuneError(msg)
    if not (math.isfinite(margin) and 0.0 <= margin < 1.0):
        msg = f'margin = {margin} must be in [0, 1)'
        raise TuneError(msg)
    try:
        sc = load_scenario(protocol)
    except ValueError as exc:
        raise TuneError(str(exc)) from None
    env, env_name = _environment(environment, sc.plant.environment)
    try:
        plant = dataclasses.replace(
            sc.plant, actuator=ActuatorParams(J_m=fr['J_m_plant'], k=k), friction=fr['friction'],
            environment=env, controller_period=1.0 / rate_hz)
    except ValueError as exc:
        msg = f'rate {rate_hz:g} Hz: {exc}'
        raise TuneError(msg) from None
    grid = SweepGrid() if grid is None else grid
    wq_max = 2.0 * math.pi * grid.omega_q_hz[1]
    if wq_max * plant.controller_period >= math.pi:
        msg = (f'omega_q up to {grid.omega_q_hz[1]:g} Hz is beyond the Nyquist frequency of '
               f'{rate_hz:g} Hz')
        raise TuneError(msg)
    pd = sc.controllers[0].params.pd
    return TuneProblem(plant=plant, reference=sc.reference, pd=pd, J_m=fr['J_m'], k=k,
                       f_m=fr['f_m'], model=fr['model'], grid=grid, margin=margin,
                       protocol=protocol, environment=env_name)


def parse_range(values: Sequence[str], name: str) -> tuple[float, float, int]:
    """Return (low, high, count) from three command-line words."""
    try:
        lo, hi, n = float(values[0]), float(values[1]), int(values[2])
    except (ValueError, IndexError):
        msg = f'--{name} needs LOW HIGH COUNT, got {" ".join(values)}'
        raise TuneError(msg) from None
    return lo, hi, n
