#!/usr/bin/env python3
"""Repair the build-machine paths that the ROS 2 PyPI wheels leave in their CMake exports.

The wheels were built under /opt/python/cp311-cp311, and their CMake export files
(share/*/cmake/*.cmake) and ament index entries
(share/ament_index/resource_index/parent_prefix_path/*) still name that prefix.
A colcon build of an interface package then stops at
"Imported target ... includes non-existent path". This rewrites, in text files only:

    /opt/python/cp311-cp311/include/python3.11          -> sysconfig include dir
    /opt/python/cp311-cp311/lib/python3.11/site-packages -> this venv's site-packages
    /opt/python/cp311-cp311                             -> this venv's prefix

Run it with the venv's interpreter (or pass --prefix). Idempotent: a second run
finds nothing to rewrite. Binary files (e.g. shared libraries that carry the
old path in debug strings) are left alone.
"""
import argparse
import os
import sys
import sysconfig

OLD_PREFIX = '/opt/python/cp311-cp311'
OLD_INCLUDE = OLD_PREFIX + '/include/python3.11'
OLD_SITE = OLD_PREFIX + '/lib/python3.11/site-packages'

# Directories (relative to the prefix) that hold CMake / ament / pkg-config text.
SCAN_DIRS = ('share', 'lib/cmake', 'lib/pkgconfig', 'lib/foonathan_memory')
MAX_SIZE = 8 * 1024 * 1024


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--prefix', default=sys.prefix, help='venv prefix (default: sys.prefix)')
    ap.add_argument('--check', action='store_true', help='only report, exit 1 if anything is left to fix')
    ap.add_argument('-v', '--verbose', action='store_true')
    args = ap.parse_args(argv)

    prefix = os.path.abspath(args.prefix)
    include = sysconfig.get_paths()['include']
    site = sysconfig.get_paths(vars={'base': prefix, 'platbase': prefix})['purelib']
    if not os.path.isfile(os.path.join(include, 'Python.h')):
        sys.stderr.write(
            f'fix_ros_wheels: Python headers not found in {include} '
            '(install the python3.11 development headers)\n')
        return 2
    if not os.path.isdir(site):
        sys.stderr.write(f'fix_ros_wheels: no site-packages at {site}\n')
        return 2

    replacements = [  # longest first, so the bare prefix goes last
        (OLD_INCLUDE.encode(), include.encode()),
        (OLD_SITE.encode(), site.encode()),
        (OLD_PREFIX.encode(), prefix.encode()),
    ]
    needle = OLD_PREFIX.encode()
    changed = []
    for rel in SCAN_DIRS:
        top = os.path.join(prefix, rel)
        for dirpath, _dirnames, filenames in os.walk(top):
            for name in filenames:
                path = os.path.join(dirpath, name)
                if os.path.islink(path):
                    continue
                try:
                    if os.path.getsize(path) > MAX_SIZE:
                        continue
                    with open(path, 'rb') as f:
                        data = f.read()
                except OSError:
                    continue
                if needle not in data or b'\0' in data:
                    continue
                new = data
                for old, repl in replacements:
                    new = new.replace(old, repl)
                changed.append(path)
                if not args.check:
                    tmp = path + '.fixtmp'
                    with open(tmp, 'wb') as f:
                        f.write(new)
                    os.chmod(tmp, os.stat(path).st_mode & 0o7777)
                    os.replace(tmp, path)
                if args.verbose:
                    print(path)

    if args.check:
        print(f'fix_ros_wheels: {len(changed)} file(s) still name {OLD_PREFIX}')
        return 1 if changed else 0
    if changed:
        print(f'fix_ros_wheels: rewrote {len(changed)} file(s) (include={include})')
    else:
        print('fix_ros_wheels: nothing to fix')
    return 0


if __name__ == '__main__':
    sys.exit(main())
