"""``python -m ros2_pip ARGS``: the ``ros2`` command with a normal interpreter start."""

from ros2_pip.cli import console_main

console_main()
