"""Files written from the code (config/*.yaml, docs/parameters.md): one command line for all.

``main`` gives a generator ``--write`` (rewrite the files that differ), ``--check`` (exit 1 naming
each file that differs, and the command that fixes it) and ``--print``.
"""
from __future__ import annotations

import argparse
import os
import sys
from typing import Callable, List, NamedTuple, Optional, Sequence


class GeneratedFile(NamedTuple):
    path: str
    text: Callable[[], str]      # what the file must hold


def stale(files: Sequence[GeneratedFile]) -> List[GeneratedFile]:
    """The files whose text on disk (missing: none) is not what they must hold."""
    out = []
    for file in files:
        try:
            with open(file.path) as handle:
                current: Optional[str] = handle.read()
        except OSError:
            current = None
        if current != file.text():
            out.append(file)
    return out


def write(files: Sequence[GeneratedFile]) -> List[str]:
    """Rewrite the files that differ; their paths."""
    written = []
    for file in stale(files):
        with open(file.path, "w") as handle:
            handle.write(file.text())
        written.append(file.path)
    return written


def main(argv, description: str, module: str, what: str,
         files: Callable[[Sequence[str]], Sequence[GeneratedFile]], names_help: str = "") -> int:
    """The command line of generator ``module`` (python3 -m MODULE) of ``what`` (e.g. "its
    dataclasses"); ``files(names)``: the files named (with ``names_help``: positional names; none:
    all), ValueError for an unknown name."""
    parser = argparse.ArgumentParser(description=description)
    action = parser.add_mutually_exclusive_group(required=True)
    action.add_argument("--write", action="store_true", help="rewrite the files that differ")
    action.add_argument("--check", action="store_true", help="exit 1 if a file differs")
    action.add_argument("--print", action="store_true", help="print the files' text")
    if names_help:
        parser.add_argument("names", nargs="*", help=names_help)
    args = parser.parse_args(argv)
    try:
        chosen = files(getattr(args, "names", ()))
    except ValueError as error:
        parser.error(str(error))
    if args.print:
        for file in chosen:
            sys.stdout.write(file.text())
        return 0
    if args.write:
        for path in write(chosen):
            print(f"wrote {os.path.relpath(os.path.realpath(path))}")
        return 0
    differ = stale(chosen)
    for file in differ:
        print(f"{os.path.relpath(os.path.realpath(file.path))} is not what {what} write: "
              f"run python3 -m {module} --write", file=sys.stderr)
    return 1 if differ else 0
