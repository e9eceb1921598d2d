"""Finding the project's binaries, and building them when they are missing.

Binaries live in <build dir>/<area>/<name> (can/gw, plant, firmware, sim). They are looked
for in $TETHER_BIN_DIR, else in <repo>/build and <repo>/build-faults (the order of
scripts/lib/fault-common.sh's fault_bin). When one is missing and TETHER_BIN_DIR is not set,
build() configures <repo>/build (Release, Ninja) if needed and builds the missing targets.
"""
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
AREAS = ("", "can/gw", "plant", "firmware", "sim")


class MissingBinary(Exception):
    """A binary is in none of the build folders (and could not be built)."""


def search_dirs(root=ROOT, env=None):
    env = os.environ if env is None else env
    dirs = []
    if env.get("TETHER_BIN_DIR"):
        dirs.append(env["TETHER_BIN_DIR"])
    dirs += [os.path.join(root, "build"), os.path.join(root, "build-faults")]
    return dirs


def find(name, root=ROOT, env=None):
    """Path of binary `name`, or None."""
    for d in search_dirs(root, env):
        for sub in AREAS:
            p = os.path.join(d, sub, name)
            if os.path.isfile(p) and os.access(p, os.X_OK):
                return p
    return None


def find_or_build(names, program, root=ROOT, env=None, log=sys.stderr):
    """{name: path} for every binary in names; builds the missing ones in <root>/build first
    (progress on `log`). Raises MissingBinary when that is not possible."""
    env = os.environ if env is None else env
    missing = [n for n in names if find(n, root, env) is None]
    if missing:
        if env.get("TETHER_BIN_DIR"):
            raise MissingBinary(f"cannot find {', '.join(missing)} in TETHER_BIN_DIR={env['TETHER_BIN_DIR']} "
                                f"(build them, or unset TETHER_BIN_DIR to build in build/)")
        build = os.path.join(root, "build")
        print(f"{program}: building {' '.join(missing)} in build/", file=log, flush=True)
        try:
            if not (os.path.isfile(os.path.join(build, "build.ninja"))
                    or os.path.isfile(os.path.join(build, "Makefile"))):
                subprocess.run(["cmake", "-S", root, "-B", build, "-G", "Ninja", "-DCMAKE_BUILD_TYPE=Release"],
                               check=True, stdout=log, stderr=log)
            subprocess.run(["cmake", "--build", build, "--target", *missing, "-j", str(os.cpu_count() or 2)],
                           check=True, stdout=log, stderr=log)
        except (OSError, subprocess.CalledProcessError) as e:
            raise MissingBinary(f"building {' '.join(missing)} failed: {e}") from e
    found = {n: find(n, root, env) for n in names}
    still = [n for n, p in found.items() if p is None]
    if still:
        raise MissingBinary(f"cannot find {', '.join(still)} after the build")
    return found
