"""``presets``: write the nodes' YAML presets and the parameter reference from their sources.

Two generated kinds of file, so that no parameter value or description is written by hand
twice:

- the presets ``mrfob_sim/config/<preset>.yaml`` (actuator, environment) and
  ``mrfob_control/config/<preset>.yaml`` (controller, reference): the node parameters that
  reproduce a scenario of ``mrfob_tools/config/scenarios`` (:func:`mrfob_tools.stack.
  node_parameters`, the mapping the lockstep runs use), each value with its unit from the
  node's schema; and the arm's (``arm``: the arm and outer loop nodes in mrfob_sim, the
  controller in mrfob_control) from the arm experiment's protocol
  (:func:`mrfob_tools.arm.nodes.arm_node_parameters`);
- ``docs/parameters.md``: every parameter of every node, from the schemas
  (:mod:`mrfob_control.schemas`, :mod:`mrfob_sim.schemas`).

``ros2 run mrfob_tools presets`` rewrites them in the source tree (``--root``, default the
checkout this module lives in); ``--check`` only compares and exits 1 naming the stale files.
``tests/tools/test_presets.py`` keeps the committed files equal to this output.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
import sys
import textwrap
from typing import NamedTuple

__all__ = ['PRESETS', 'Preset', 'generated_paths', 'installed_config', 'main',
           'preset_parameters', 'render']


def installed_config(package: str) -> Path:
    """Return the folder where ``package`` installs its presets (``share/<package>/config``)."""
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory(package)) / 'config'


class Preset(NamedTuple):
    """A preset: the scenario run of each joint, the joint names, what it sets up."""

    runs: tuple[tuple[str, int], ...]  # (scenario, index of its controller) per joint
    joints: tuple[str, ...]  # (): one joint, plain names; else the joint_state profile
    what: str
    # 'scenario': runs name scenarios of mrfob_tools/config/scenarios, for the actuator,
    # environment, controller and reference; 'arm': the arm experiment (runs: ((arm,
    # controller index),)), for the arm, outer loop and controller nodes.
    source: str = 'scenario'


# The one registry of presets: each writes <name>.yaml for both packages.
PRESETS = {
    'simulation': Preset((('fig4b', 0),), (), 'paper Section IV (Figs. 4-5): Table I simulation '
                         'column, LuGre friction of eq. (18), stiff environment J_e = 1, k_e = '
                         '1000 (critically damped), 10 kHz, omega_q = 2 pi 100 rad/s, PD + '
                         'MR-FOB with J_r = 1.1 J_m, f_r = 0, chirp reference 0 -> 15 Hz at 15 s'),
    'validation': Preset((('fig7', 3),), (), 'paper Section V / Fig. 7 in simulation: Table I '
                         'validation column, static friction of eq. (21), soft environment (J_e '
                         '= 0.001, k_e = 5, critically damped) switching to stiff (J_e = 1, k_e '
                         '= 100, critically damped) at 15 s, 2 kHz, omega_q = 2 pi 20 rad/s, PD '
                         '+ MR-FOB with f_r = f_m, square-wave reference 0.6 + 0.2 sgn(sin(2 pi '
                         '0.2 t))'),
    'two_joints': Preset((('fig7', 3), ('fig7', 2)), ('joint1', 'joint2'),
                         'two series-elastic joints in the ros2_control profile (joint_state): '
                         'joint1 as the validation preset (Fig. 7, MR-FOB f_r = f_m), joint2 the '
                         'same actuator and environment with the MR-FOB f_r = 0; JointState on '
                         '/joint_states, effort commands on /effort_controller/commands'),
    'six_joints': Preset((('fig7', 3),) * 6, tuple(f'joint{i}' for i in range(1, 7)),
                         'six series-elastic joints in the ros2_control profile (joint_state), '
                         'each as the validation preset (Fig. 7, MR-FOB f_r = f_m) with its own '
                         'actuator and environment: the real-time load of a six-joint arm with '
                         'one JointState in and one effort command out per period'),
    'arm': Preset((('arm', 4),), (), 'the six-joint SEA arm on MuJoCo (docs/arm.md) under an '
                  'MR-FOB per joint (f_r = f_m, Table I values at every joint), the outer loop '
                  "pushing on the surface with the arm experiment's force steps and sine; soft "
                  'surface (2000 N/m) switching to stiff (50000 N/m) at 10 s; JointState on '
                  '/joint_states (motor side as <joint>_motor), effort commands on '
                  '/effort_controller/commands, 2 kHz', source='arm'),
}
# Set per run (command line), not by a preset.
_PER_RUN = {'timing', 'duration', 'tau_max', 'use_sim_time'}
_PACKAGES = {'scenario': (('mrfob_sim', ('actuator', 'environment')),
                          ('mrfob_control', ('controller', 'reference'))),
             'arm': (('mrfob_sim', ('arm', 'outer_loop')), ('mrfob_control', ('controller',)))}
_SOURCE_ROOT = Path(__file__).resolve().parents[2]


def _schemas(joints: Sequence[str] = ('joint1',)) -> dict:
    from mrfob_control.schemas import controller_schema, reference_schema
    from mrfob_sim.schemas import actuator_schema, environment_schema

    return {s.node: s for s in (actuator_schema(joints), environment_schema(joints),
                                controller_schema(joints), reference_schema(joints))}


def _arm_schemas() -> dict:
    from mrfob_control.schemas import controller_schema
    from mrfob_sim.arm_schemas import arm_schema, outer_loop_schema
    from mrfob_sim.core.arm import ARM_JOINTS

    return {s.node: s for s in (arm_schema(), outer_loop_schema(),
                                controller_schema(ARM_JOINTS))}


def _yaml_value(value) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(_yaml_value(v) for v in value) + ']'
    if isinstance(value, float):
        return repr(value)
    return str(value)


def preset_parameters(name: str) -> dict[str, dict]:
    """Return the node parameters of preset ``name`` per node (the mapping lockstep runs use).

    Real-time timing; the per-run ones (duration, torque limits ...) are still in: the
    preset files leave them out.
    """
    from mrfob_tools.offline.scenario import load_scenario
    from mrfob_tools.stack import joint_node_parameters, node_parameters

    preset = PRESETS[name]
    if preset.source == 'arm':
        from mrfob_tools.arm.nodes import arm_node_parameters
        from mrfob_tools.arm.protocol import ArmProtocol, default_controllers

        ((_, index),) = preset.runs
        protocol = ArmProtocol()
        return arm_node_parameters(protocol, default_controllers(protocol.arm)[index],
                                   timing='realtime')
    runs = []
    for scenario_name, index in preset.runs:
        sc = load_scenario(scenario_name)
        runs.append((sc, sc.controllers[index]))
    if not preset.joints:
        ((sc, spec),) = runs
        return node_parameters(sc, spec, timing='realtime')
    return joint_node_parameters(runs, preset.joints, timing='realtime')


def _preset_text(name: str, nodes: Sequence[str]) -> str:
    preset = PRESETS[name]
    values = preset_parameters(name)
    joints = preset.joints or ('joint1',)
    if preset.source == 'arm':
        from mrfob_tools.arm.protocol import ArmProtocol, default_controllers

        ((_, index),) = preset.runs
        label = default_controllers(ArmProtocol().arm)[index].label
        head = ['the arm', f'# experiment (mrfob_tools/arm/protocol.py, controller {label!r});',
                '# do not edit by hand.']
        use = ['#   -p timing:=lockstep (and -p use_sim_time:=true for the controller) for a',
               "# lockstep run. The torque limits are the arm's motors' (30 N m)."]
        schemas = _arm_schemas()
    else:
        if not preset.joints:
            ((scenario_name, index),) = preset.runs
            source = (f'# mrfob_tools/config/scenarios/{scenario_name}.yaml (controller '
                      f'{index}); do not edit by hand.')
        else:
            source = ('# ' + ', '.join(f'{j}: {sc}.yaml controller {i}' for j, (sc, i) in
                                       zip(joints, preset.runs, strict=True))
                      + '; do not edit by hand.')
        head = [None, source]
        use = ['#   -p timing:=lockstep (and -p use_sim_time:=true for controller and '
               'reference)',
               "# for a lockstep run. The torque limits are left at the nodes' defaults (50 N m)."]
        schemas = _schemas(joints)
    first = f'# Preset "{name}": written by `ros2 run mrfob_tools presets` from'
    lines = [f'{first} {head[0]}' if head[0] else first, *head[1:]]
    lines += textwrap.wrap(preset.what, 92, initial_indent='# ', subsequent_indent='# ')
    lines += ['# Use: ros2 run <pkg> <node> --ros-args --params-file <this file>; add', *use]
    keep_limits = preset.source == 'arm'  # the arm's motors' own, not the nodes' defaults
    for i, node in enumerate(nodes):
        if i:
            lines.append('')
        lines += [f'{node}:', '  ros__parameters:']
        for key, value in values[node].items():
            limit = key.rsplit('.', 1)[-1] == 'tau_max'
            if (key in _PER_RUN or limit) and not (keep_limits and limit):
                continue
            unit = schemas[node][key].unit
            first_value = value[0] if isinstance(value, list) and value else value
            numeric = isinstance(first_value, (int, float)) and not isinstance(first_value, bool)
            comment = f'  # [{unit}]' if unit and numeric else ''
            lines.append(f'    {key}: {_yaml_value(value)}{comment}')
    return '\n'.join(lines) + '\n'


def _cell(text) -> str:
    return str(text).replace('|', '\\|')


def _reference_text() -> str:
    lines = ['# Parameters of the mrfob nodes', '',
             'Written by `ros2 run mrfob_tools presets` from the node schemas '
             '(`mrfob_control/mrfob_control/schemas.py`, `mrfob_sim/mrfob_sim/schemas.py`); '
             'do not edit by hand. Units are SI; omega_* are in rad/s. "Rule" is what the node '
             'accepts (`ros2 param describe` states the same); read-only parameters are set at '
             'start-up only. "Feeds" names the core field the value goes to.', '']
    from mrfob_sim.arm_schemas import arm_reference_schema, outer_loop_schema

    for node, schema in {**_schemas(), 'arm': arm_reference_schema(),
                         'outer_loop': outer_loop_schema()}.items():
        lines += [f'## {node}', '',
                  '| parameter | type | default | unit | rule | read-only | feeds | '
                  'description |', '|---|---|---|---|---|---|---|---|']
        for p in schema:
            default = '(empty)' if p.default in (None, '') else _yaml_value(p.default)
            lines.append('| ' + ' | '.join(_cell(c) for c in (
                f'`{p.name}`', p.type, default, p.unit, p.rule, 'yes' if p.read_only else '',
                f'`{p.feeds}`' if p.feeds else '', p.description)) + ' |')
        lines.append('')
    return '\n'.join(lines)


_REFERENCE = 'docs/parameters.md'


def _preset_files():
    """Yield (path, preset name, its nodes) of every preset file, in order."""
    for name, preset in PRESETS.items():
        for package, nodes in _PACKAGES[preset.source]:
            yield f'{package}/config/{name}.yaml', name, nodes


def generated_paths() -> list[str]:
    """Return the path (relative to the repository root) of every generated file, in order.

    Without rendering them (that runs the scenarios' mappings: most of a second).
    """
    return [*(path for path, _, _ in _preset_files()), _REFERENCE]


def render() -> dict[str, str]:
    """Return {path relative to the repository root: text} of every generated file."""
    files = {path: _preset_text(name, nodes) for path, name, nodes in _preset_files()}
    files[_REFERENCE] = _reference_text()
    return files


def main(argv: Sequence[str] | None = None) -> int:
    """Write (or with --check compare) the generated files; see the module docstring."""
    import argparse

    parser = argparse.ArgumentParser(prog='presets', description=__doc__.splitlines()[0])
    parser.add_argument('--root', type=Path, default=_SOURCE_ROOT,
                        help='repository root to write into (default: %(default)s)')
    parser.add_argument('--check', action='store_true',
                        help='only compare; exit 1 if a file differs from what would be written')
    args = parser.parse_args(argv)
    stale = []
    for rel, text in render().items():
        path = args.root / rel
        current = path.read_text(encoding='utf-8') if path.is_file() else None
        if current == text:
            continue
        stale.append(rel)
        if not args.check:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text, encoding='utf-8')
            print(f'wrote {rel}')
    if args.check and stale:
        print(f'presets: error: out of date: {", ".join(stale)} (run: ros2 run mrfob_tools '
              'presets)', file=sys.stderr)
        return 1
    if not stale:
        print('presets: all generated files are up to date')
    return 0


if __name__ == '__main__':
    sys.exit(main())
