"""The arm experiment (issue 26): the six-joint SEA arm under the project's joint controllers.

- :mod:`.protocol`: :class:`ArmProtocol` (force steps and sine, soft then stiff surface) and
  the five controllers;
- :mod:`.runner`: :func:`run_arm`, the offline closed loop;
- :mod:`.metrics`, :mod:`.passivity`, :mod:`.figures`, :mod:`.report`: the report's numbers,
  the guard question, the pictures and the tables;
- :mod:`.cli`: ``ros2 run mrfob_tools arm_experiment --out DIR``.
"""
