"""Point the CMake exports of the ROS 2 Jazzy wheels at this virtual environment.

The wheels' exported CMake targets carry absolute paths of the machine that built them
(``/opt/python/cp3XX-cp3XX/include/python3.XX`` and ``.../lib/python3.XX/site-packages``);
CMake stops at "Imported target ... includes non-existent path" until they name this
interpreter's include directory and this venv's site-packages (docs/pip_install.md).
Idempotent: a second run finds nothing to rewrite.  Usage: ``python fix_ros_wheels.py VENV``.
"""

from __future__ import annotations

from pathlib import Path
import re
import sys
import sysconfig

BUILD_PREFIX = re.compile(
    r'/opt/python/cp3\d+-cp3\d+/(?:(?P<inc>include/python3\.\d+)|(?P<site>lib/python3\.\d+/site-packages))')


def main(argv: list[str]) -> int:
    """Rewrite the build-machine paths under VENV/share; return the exit status."""
    if len(argv) != 1:
        print('usage: fix_ros_wheels.py VENV', file=sys.stderr)
        return 2
    share = Path(argv[0]) / 'share'
    include = Path(sysconfig.get_paths()['include'])
    site = Path(sysconfig.get_paths()['purelib'])
    if not (include / 'Python.h').is_file():
        print(f'fix_ros_wheels: {include}/Python.h is missing; install the Python headers '
              '(Debian: apt-get install python3-dev)', file=sys.stderr)
        return 1

    def replace(match: re.Match) -> str:
        return str(include) if match.group('inc') else str(site)

    changed = 0
    for path in sorted(share.rglob('*.cmake')):
        text = path.read_text()
        new = BUILD_PREFIX.sub(replace, text)
        if new != text:
            path.write_text(new)
            changed += 1
    print(f'[setup] wheel fixes: rewrote build-machine paths in {changed} CMake file(s)')
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
