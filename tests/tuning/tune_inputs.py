"""A friction.yaml as identify writes it (Table I validation values) for the tuning tests."""

from __future__ import annotations

import yaml

FRICTION = {
    'controller': {'ros__parameters': {'J_m': 0.14, 'model.f_m': 0.26, 'model.f_c': 0.401,
                                       'model.f_s': 0.439, 'model.v_s': 0.01}},
    'actuator': {'ros__parameters': {'J_m': 0.14, 'friction_model': 'stribeck',
                                     'friction_preset': 'validation', 'friction.f_m': 0.26,
                                     'friction.f_c': 0.401, 'friction.f_s': 0.439,
                                     'friction.v_s': 0.01}},
}


def write_friction(path, **changes):
    """Write FRICTION (controller values changed by ``changes``) to ``path``."""
    data = {k: {'ros__parameters': dict(v['ros__parameters'])} for k, v in FRICTION.items()}
    data['controller']['ros__parameters'].update(changes)
    path.write_text(yaml.safe_dump(data))
    return path
