"""A robot computer installs mrfob_control without mrfob_sim: nothing in it may need the simulator.

The checks run in a child interpreter where ``import mrfob_sim`` fails (``sys.modules`` entry
set to None, which makes every import of it raise ImportError), as on a machine without the
package: every module of mrfob_control imports, and a controller node built there answers an
actuator state with a torque command.
"""

from __future__ import annotations

import subprocess
import sys

_CHILD = r"""
import importlib, pkgutil, sys, time
sys.modules['mrfob_sim'] = None  # as if the simulator were not installed
try:
    import mrfob_sim  # noqa: F401
except ImportError:
    pass
else:
    raise SystemExit('mrfob_sim is still importable')
import mrfob_control
names = sorted(m.name for m in pkgutil.walk_packages(mrfob_control.__path__, 'mrfob_control.'))
for name in names:
    importlib.import_module(name)
print('imported', len(names))

import rclpy
from rclpy.parameter import Parameter
from rclpy.executors import SingleThreadedExecutor
from mrfob_control.controller_node import ControllerNode
from mrfob_control.ros.timing import state_qos
from mrfob_interfaces.msg import ActuatorState, TorqueCommand

ctx = rclpy.Context()
rclpy.init(context=ctx)
node = ControllerNode(context=ctx, parameter_overrides=[Parameter('rate_hz', value=200.0)])
io = rclpy.create_node('io', context=ctx)
qos = state_qos('realtime')
pub = io.create_publisher(ActuatorState, 'actuator_state', qos)
got = []
io.create_subscription(TorqueCommand, 'tau_m_cmd', lambda m: got.append(m), qos)
ex = SingleThreadedExecutor(context=ctx)
ex.add_node(node)
ex.add_node(io)
deadline = time.monotonic() + 20.0
while time.monotonic() < deadline and not any(m.state_stamp.sec or m.state_stamp.nanosec
                                              for m in got):
    s = ActuatorState()
    s.header.stamp = io.get_clock().now().to_msg()
    s.tau_e = 0.1
    pub.publish(s)
    ex.spin_once(timeout_sec=0.005)
fresh = [m for m in got if m.state_stamp.sec or m.state_stamp.nanosec]
print('commands', len(got), 'from states', len(fresh), 'tau_m', fresh[-1].tau_m if fresh else None)
ex.shutdown()
node.destroy_node()
io.destroy_node()
rclpy.try_shutdown(context=ctx)
"""


def test_every_control_module_imports_and_the_node_runs_without_mrfob_sim():
    """All mrfob_control modules import and the controller commands torque with no simulator."""
    result = subprocess.run([sys.executable, '-c', _CHILD], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr[-3000:]
    lines = dict(line.split(' ', 1) for line in result.stdout.splitlines() if ' ' in line)
    assert int(lines['imported']) >= 20, result.stdout
    _, _, _, fresh, _, tau_m = lines['commands'].split()
    assert int(fresh) >= 1, result.stdout
    # tau_ref = 0, tau_e = 0.1 N m: u = 0 + 5 (0 - 0.1) + D term, plus the observer's first
    # output (z = 0, theta_dot = 0): a finite command near -0.5 N m.
    assert abs(float(tau_m) + 0.5) < 0.5, result.stdout
