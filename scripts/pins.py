"""Exact pins of a venv's PyPI packages, for scripts/lock.sh (writes the lock files) and
scripts/setup.sh (checks an installed venv against them). Run with the venv's interpreter:

  python scripts/pins.py freeze [--exclude LOCK]... REQUIREMENTS...
      prints name==version of every distribution that REQUIREMENTS need, directly or through
      their dependencies (markers evaluated for this interpreter, extras followed), as installed;
      with --exclude, leaves out what LOCK already pins at that version. Distributions that come
      from outside the venv (Debian's dist-packages through --system-site-packages) are listed
      too, in a block of their own: they are part of what the tests run with.
  python scripts/pins.py check --lock LOCK [--lock LOCK]... REQUIREMENTS...
      exit 1, naming them, when a needed distribution is not pinned in the LOCK files or its
      installed version is not the pinned one (a requirement added without re-locking).

Only the standard library and ``packaging`` (pip's own copy when it is not installed).
"""
import argparse
import re
import sys
from importlib import metadata

try:
    from packaging.requirements import Requirement
    from packaging.utils import canonicalize_name
except ImportError:  # pragma: no cover - the venvs have it (pytest needs it); pip always has it
    from pip._vendor.packaging.requirements import Requirement
    from pip._vendor.packaging.utils import canonicalize_name


def requirement_lines(path):
    """The requirement specifiers of a requirements file (comments and blank lines left out;
    nested -r files followed; other options are not used by this repository's files)."""
    out = []
    with open(path) as f:
        for raw in f:
            line = re.sub(r"(^|\s)#.*$", "", raw).strip()
            if not line:
                continue
            if line.startswith(("-r ", "--requirement ")):
                nested = line.split(None, 1)[1]
                out += requirement_lines(nested if nested.startswith("/") else
                                         path.rsplit("/", 1)[0] + "/" + nested)
            elif line.startswith("-"):
                raise SystemExit(f"pins: {path}: option {line!r} is not supported here")
            else:
                out.append(line)
    return out


def closure(requirement_files):
    """{canonical name: Distribution} of everything the files' requirements need, installed."""
    found = {}
    done = set()
    todo = [(Requirement(line), "") for path in requirement_files for line in requirement_lines(path)]
    missing = []
    while todo:
        req, extra = todo.pop()
        if req.marker is not None and not req.marker.evaluate({"extra": extra}):
            continue
        name = canonicalize_name(req.name)
        try:
            dist = found.get(name) or metadata.distribution(req.name)
        except metadata.PackageNotFoundError:
            missing.append(str(req))
            continue
        found[name] = dist
        if not req.specifier.contains(dist.version, prereleases=True):
            missing.append(f"{req} (installed {dist.version})")
        for wanted in ("",) + tuple(sorted(req.extras)):
            if (name, wanted) in done:
                continue
            done.add((name, wanted))
            for dep in dist.requires or []:
                todo.append((Requirement(dep), wanted))
    if missing:
        raise SystemExit("pins: not installed as required: " + ", ".join(sorted(missing)))
    return found


def read_lock(path):
    """{canonical name: version} of a lock file's name==version lines."""
    pins = {}
    for line in requirement_lines(path):
        m = re.match(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==([^\s;]+)$", line)
        if not m:
            raise SystemExit(f"pins: {path}: not an exact pin: {line!r}")
        pins[canonicalize_name(m.group(1))] = m.group(2)
    return pins


def in_venv(dist):
    """True when the distribution is installed in this venv (not in the base interpreter's or
    the system's site packages)."""
    location = str(dist.locate_file(""))
    return location.startswith(sys.prefix) and sys.prefix != sys.base_prefix


def freeze(args):
    excluded = {}
    for path in args.exclude:
        excluded.update(read_lock(path))
    dists = closure(args.requirements)
    own, outside = [], []
    for name, dist in dists.items():
        if excluded.get(name) == dist.version:
            continue
        if name in excluded:
            raise SystemExit(f"pins: {name} is {dist.version} here but {excluded[name]} in the excluded lock")
        line = f"{dist.metadata['Name']}=={dist.version}"
        (own if in_venv(dist) else outside).append(line)
    for line in sorted(own, key=str.lower):
        print(line)
    if outside:
        print("# Already installed outside the venv (Debian's python3-* packages, seen through")
        print("# --system-site-packages) at these versions; pip installs them where they are not:")
        for line in sorted(outside, key=str.lower):
            print(line)
    return 0


def check(args):
    pins = {}
    for path in args.lock:
        pins.update(read_lock(path))
    problems = []
    for name, dist in sorted(closure(args.requirements).items()):
        if name not in pins:
            problems.append(f"{dist.metadata['Name']} {dist.version} is not pinned")
        elif pins[name] != dist.version:
            problems.append(f"{dist.metadata['Name']} is {dist.version}, pinned {pins[name]}")
    if problems:
        print("pins: the venv does not match " + ", ".join(args.lock) + ": " + "; ".join(problems)
              + " - run: bash scripts/lock.sh", file=sys.stderr)
        return 1
    print(f"pins: all {len(closure(args.requirements))} distributions as pinned in " + ", ".join(args.lock))
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser(prog="pins.py")
    sub = ap.add_subparsers(dest="command", required=True)
    f = sub.add_parser("freeze")
    f.add_argument("--exclude", action="append", default=[])
    f.add_argument("requirements", nargs="+")
    c = sub.add_parser("check")
    c.add_argument("--lock", action="append", required=True)
    c.add_argument("requirements", nargs="+")
    args = ap.parse_args(argv)
    return freeze(args) if args.command == "freeze" else check(args)


if __name__ == "__main__":
    sys.exit(main())
