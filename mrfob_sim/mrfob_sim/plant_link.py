"""One physical plant: the actuator and environment nodes of one process, coupled in memory.

Apart, the actuator and the environment nodes exchange their states over topics every period
(the split couplings of :mod:`mrfob_sim.core.integrator`). In one process (composed) that
exchange would cost four messages a period and a timer of its own for the environment, for a
coupling that the offline runner integrates in memory. So when an actuator node and an
environment node are built in the same context and namespace with the same joints, timing,
rate, RK4 step and coupling, they link: the actuator's tick integrates both sides of every
joint in one kernel call (:class:`mrfob_sim.core.joints.PlantJoints`, the state rows shared
with the environment's simulators), with the configured coupling (``monolithic`` too, which
needs both in one process), and the environment node publishes its states from that tick.
Each node keeps its name, parameters and topics; a live change of J_e, d_e or k_e applies from
the next period, as apart. When one of them is destroyed the other goes back to the coupling
over topics (and so to its fail-safe on a lost partner).
"""

from __future__ import annotations

import weakref

__all__ = ['PlantLink']


class PlantLink:
    """The actuator and the environment node of one context and namespace (see module)."""

    _links: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()

    def __init__(self) -> None:
        self.actuator = None
        self.environment = None
        self.linked = False

    @classmethod
    def join(cls, node, role: str) -> PlantLink:
        """Register ``node`` as the ``role`` ('actuator' or 'environment'); link if possible."""
        links = cls._links.setdefault(node.context, {})
        link = links.setdefault(node.get_namespace(), cls())
        if getattr(link, role) is not None and getattr(link, role) is not node:
            node.get_logger().warn(f'another {role} node runs in this process and namespace; '
                                   'this one is coupled over topics')
            return cls()  # a link of its own, never linked
        setattr(link, role, node)
        link._try()
        return link

    def leave(self, node) -> None:
        """``node`` is being destroyed: unlink its partner (back to the topics)."""
        partner = self.environment if node is self.actuator else self.actuator
        if self.linked:
            self.linked = False
            self.actuator.on_unlinked()
            self.environment.on_unlinked()
            if partner is not None:
                partner.get_logger().info(f'{node.get_name()} is gone: coupled over topics again')
        if node is self.actuator:
            self.actuator = None
        elif node is self.environment:
            self.environment = None

    def _try(self) -> None:
        act, env = self.actuator, self.environment
        if act is None or env is None or self.linked:
            return
        why = _mismatch(act, env)
        if why:
            act.get_logger().warn(f'not coupled in memory with {env.get_name()} ({why}): '
                                  'over topics')
            return
        self.linked = True
        rows = act.on_linked(env)
        env.on_linked(act, rows)
        act.get_logger().info(f'coupled in memory with {env.get_name()} (one plant, coupling '
                              f'{act.coupling_name})')


def _mismatch(act, env) -> str | None:
    """Why ``act`` and ``env`` cannot share one integrator, or None."""
    if set(act.joint_names) != set(env.joint_names):
        return f'joints {act.joint_names} and {env.joint_names}'
    for name in ('timing', 'coupling_name', 'h', 'period'):
        if getattr(act, name) != getattr(env, name):
            return f'{name} {getattr(act, name)!r} and {getattr(env, name)!r}'
    return None
