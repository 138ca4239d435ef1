"""rclpy plumbing every mrfob node shares: parameters from schemas, timing, spinning, scheduling.

It lives in the controller package, the one a robot computer installs anyway; the simulator's
nodes use the same plumbing (``mrfob_sim`` depends on ``mrfob_control``, never the reverse).
"""
