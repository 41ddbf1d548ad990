"""Rewrite the manylinux build prefix baked into the ROS 2 Jazzy wheels.

The wheels were built in a manylinux container under ``/opt/python/cp311-cp311``.
About a hundred CMake config files and ament-index entries in the venv still name
that prefix, so building an interface package against them fails with
``includes non-existent path "/opt/python/cp311-cp311/include/python3.11"``.
This rewrites the prefix to this venv, idempotently (a second run finds nothing).

Usage: python scripts/fix_wheel_paths.py VENV
"""

from __future__ import annotations

from pathlib import Path
import sys
import sysconfig

OLD_PREFIX = '/opt/python/cp311-cp311'


def replacements(venv: Path) -> list[tuple[str, str]]:
    """Most specific first: include dir, site-packages, then the bare prefix."""
    include = sysconfig.get_paths()['include']
    site = sysconfig.get_paths(vars={'base': str(venv), 'platbase': str(venv)})['purelib']
    return [
        (f'{OLD_PREFIX}/include/python3.11', include),
        (f'{OLD_PREFIX}/lib/python3.11/site-packages', site),
        (OLD_PREFIX, str(venv)),
    ]


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    venv = Path(argv[1]).resolve()
    roots = [venv / 'share', venv / 'lib' / 'cmake']
    pairs = replacements(venv)
    changed = 0
    for root in roots:
        if not root.is_dir():
            continue
        for path in root.rglob('*'):
            if not path.is_file() or path.is_symlink():
                continue
            try:
                text = path.read_text()
            except (UnicodeDecodeError, OSError):
                continue
            if OLD_PREFIX not in text:
                continue
            for old, new in pairs:
                text = text.replace(old, new)
            path.write_text(text)
            changed += 1
    print(f'[setup] rewrote {OLD_PREFIX} in {changed} files')
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv))
