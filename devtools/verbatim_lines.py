"""Count the long lines of devtools/ that also stand, word for word, in ros2cli's source.

    python devtools/verbatim_lines.py --ros2cli <ros2cli git dir> [--ref jazzy] [PATH ...]

A line is long when it has at least 25 characters once its indentation and trailing blanks
are stripped, and it is not an import; it stands verbatim in ros2cli when some line of any
file of ros2cli at REF, stripped the same way, is equal to it. The ros2cli repository may be
a bare clone (it is read with ``git archive``). Prints each file with verbatim lines, those
lines with ``-v``, and the total: ``N of M long lines (P %)``. Exit status 0; 2 when the
repository cannot be read.
"""

from __future__ import annotations

import argparse
import io
import subprocess
import sys
import tarfile
from pathlib import Path

MIN_LENGTH = 25  # [characters] of a stripped line to count
SUFFIXES = ('.py', '.md', '.toml', '.cfg', '.txt', '.xml', '.yaml', '.sh')


def is_long(line: str) -> bool:
    """Whether a stripped line counts: long enough and not an import."""
    if len(line) < MIN_LENGTH:
        return False
    return not (line.startswith('import ') or
                (line.startswith('from ') and ' import ' in line))


def reference_lines(git_dir: str, ref: str) -> set[str]:
    """Every stripped line of every text file of the repository at ``ref``."""
    archive = subprocess.run(['git', f'--git-dir={git_dir}', 'archive', '--format=tar', ref],
                             capture_output=True, check=True).stdout
    lines: set[str] = set()
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        for member in tar:
            if not member.isfile():
                continue
            data = tar.extractfile(member).read()
            if b'\0' in data:  # binary
                continue
            lines.update(line.strip() for line in data.decode('utf-8', 'replace').splitlines())
    return lines


def files(paths: list[Path]) -> list[Path]:
    """Return the text files under ``paths``, without build output and caches."""
    found = []
    for path in paths:
        candidates = [path] if path.is_file() else sorted(path.rglob('*'))
        for file in candidates:
            parts = set(file.parts)
            if file.is_file() and file.suffix in SUFFIXES and not parts & {
                    '__pycache__', 'build', '.venv'} and not any(
                    p.endswith('.egg-info') for p in file.parts):
                found.append(file)
    return found


def main(argv: list[str] | None = None) -> int:
    """Print the per-file and total counts; see the module docstring."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--ros2cli', required=True, help='ros2cli git directory (bare is fine)')
    parser.add_argument('--ref', default='jazzy', help='branch or tag (default: %(default)s)')
    parser.add_argument('-v', '--verbose', action='store_true', help='print the lines too')
    parser.add_argument('paths', nargs='*', type=Path,
                        default=[Path(__file__).resolve().parent],
                        help='files or folders to check (default: devtools/)')
    args = parser.parse_args(argv)
    try:
        reference = reference_lines(args.ros2cli, args.ref)
    except (subprocess.CalledProcessError, OSError) as error:
        print(f'cannot read {args.ref} of {args.ros2cli}: {error}', file=sys.stderr)
        return 2
    total = same = 0
    for file in files(args.paths):
        long_lines = [line.strip() for line in file.read_text(encoding='utf-8').splitlines()
                      if is_long(line.strip())]
        hits = [line for line in long_lines if line in reference]
        total += len(long_lines)
        same += len(hits)
        if hits:
            print(f'{file}: {len(hits)} of {len(long_lines)}')
            if args.verbose:
                for line in hits:
                    print(f'    {line}')
    share = 100.0 * same / total if total else 0.0
    print(f'{same} of {total} long lines ({share:.1f} %) stand verbatim in ros2cli {args.ref}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
