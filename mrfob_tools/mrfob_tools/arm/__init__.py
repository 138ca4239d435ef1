"""The arm experiment (issue 26): the six-joint SEA arm under the project's joint controllers.

- :mod:`.protocol`: :class:`ArmProtocol` (force steps and sine, soft then stiff surface) and
  the five controllers;
- :mod:`.runner`: :func:`run_arm`, the offline closed loop;
- :mod:`.metrics`, :mod:`.figures`, :mod:`.passivity`: the report's numbers and pictures;
- :mod:`.cli`: ``ros2 run mrfob_tools arm_experiment --out DIR``.
"""
