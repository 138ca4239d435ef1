"""How much of the ``ros2`` stand-in stands verbatim in ros2cli: the share of its long lines.

    python devtools/ros2cli_overlap.py ROS2CLI_GIT_DIR [--ref jazzy] [--min 25]

A line counts when, stripped of indentation, it is at least ``--min`` characters long and is
not an import; it is verbatim when the same stripped line occurs in any ``.py`` file of
ros2cli at ``--ref`` (read with ``git show``, so a bare clone or a mirror will do, e.g. the
one ``fetch github:ros2/ros2cli`` brings). Prints the share and the lines found, so each can
be judged (a usage string ros2cli users type is expected to match).
"""

from __future__ import annotations

import argparse
from pathlib import Path
import subprocess
import sys

HERE = Path(__file__).resolve().parent


def _long_lines(text: str, minimum: int) -> list[str]:
    out = []
    for line in text.splitlines():
        s = line.strip()
        if len(s) >= minimum and not s.startswith(('import ', 'from ')):
            out.append(s)
    return out


def ros2cli_lines(git_dir: str, ref: str, minimum: int) -> set[str]:
    """Return the stripped long lines of every .py file of ros2cli at ``ref``."""
    files = subprocess.run(['git', '--git-dir', git_dir, 'ls-tree', '-r', '--name-only', ref],
                           capture_output=True, text=True, check=True).stdout.split()
    lines: set[str] = set()
    for name in files:
        if name.endswith('.py'):
            text = subprocess.run(['git', '--git-dir', git_dir, 'show', f'{ref}:{name}'],
                                  capture_output=True, text=True, check=True).stdout
            lines.update(_long_lines(text, minimum))
    return lines


def main(argv=None) -> int:
    """Print the share of the stand-in's long lines found verbatim in ros2cli."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('git_dir', help="ros2cli's git directory (a clone's .git or a mirror)")
    p.add_argument('--ref', default='jazzy')
    p.add_argument('--min', type=int, default=25, dest='minimum')
    args = p.parse_args(argv)
    theirs = ros2cli_lines(args.git_dir, args.ref, args.minimum)
    ours, same = 0, []
    for path in sorted((HERE / 'ros2_pip' / 'ros2_pip').rglob('*.py')):
        for line in _long_lines(path.read_text(), args.minimum):
            ours += 1
            if line in theirs:
                same.append(f'{path.relative_to(HERE)}: {line}')
    print('\n'.join(same))
    print(f'{len(same)} of {ours} long lines ({100 * len(same) / max(ours, 1):.2f} %) of '
          f'devtools/ros2_pip stand verbatim in ros2cli {args.ref} (>= {args.minimum} '
          'characters, imports aside)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
