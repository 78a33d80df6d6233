"""The docs' measured figures, written from the saved bench output under docs/results/.

A figure in README.md or docs/*.md that a bench measured sits in a marked block::

    <!-- figures: verify_all.txt -->
    ```
    RESULT suite=thesis runs=500 ...
    ```
    <!-- /figures -->

and is written from ``docs/results/verify_all.txt``: one file per bench run, the bench's own
printed output (its RESULT or SWEEP lines; for a sweep's table the table of its ``sweep.md``),
whose first line is a comment (``# ...``) giving the command and the date that produced it.
Further ``#`` lines are comments too and are not shown. The block's rendering is the word after
the file name (see ``RENDERINGS``):

- ``lines`` (the default): the file's lines as a code block;
- ``verbatim``: the file's lines as they are (a markdown table the bench wrote);
- ``table:NAME``: a markdown table, one row per line, by the spec ``TABLES[NAME]``.

To refresh a figure: run its bench, save what it printed to docs/results/FILE with the first line
``# COMMAND   (DATE, the machine)``, then::

    python3 -m leela_docking.analysis.doc_figures --write    # rewrite the stale blocks
    python3 -m leela_docking.analysis.doc_figures --check    # exit 1 naming each stale block

The saved files and the commands that produce them:

- ``verify_all.txt``: ``bash bench/verify --suite all --runs 500`` (its four RESULT lines);
- ``verify_robot.txt``: ``bash bench/verify --suite robot``;
- ``verify_moved_sweep.txt``: ``bash bench/verify --suite moved --sweep lidar.station_follow_distance=0,0.3``
  (its SWEEP lines);
- ``verify_wide_rendered.txt``: ``bash bench/verify --suite wide --runs 500 --camera rendered``;
- ``deadband_sweep.txt``: ``bash bench/verify --suite wide --runs 200 --sweep motor.deadband=0:0.05:0.005``
  (the table of the report folder's ``sweep.md``);
- ``soak_200.txt``: ``bash bench/soak --cycles 200`` (its last line);
- ``calibrate_mount.txt``: ``bash bench/calibrate_mount --picture docs/images/mount_calibration_contact.png``
  (its ``trial N:``, ``uncalibrated:``, ``calibrated:`` and RESULT lines);
- ``guidance_table.txt``: ``bash bench/guidance_table --runs 200`` (its RESULT lines);
- ``detector_idle.txt``, ``render.txt``: ``bash bench/detector_idle``, ``bash bench/render`` (their
  RESULT lines);
- ``station_manager.txt``: ``bash bench/station_manager``, run three times (the RESULT line of each).

Pure Python, no ROS.
"""
from __future__ import annotations

import argparse
import glob
import os
import re
import sys
from typing import Dict, List, Mapping, NamedTuple, Optional, Sequence, Tuple

from ..core.config import package_file

BEGIN = re.compile(r"^<!-- figures: (?P<file>\S+)(?: (?P<render>\S+))? -->\s*$")
END = re.compile(r"^<!-- /figures -->\s*$")
_FIELD = re.compile(r"(\w+)=(\S*)")


class FiguresError(ValueError):
    """A block or a result file the generator cannot render: says which and why."""


class TableSpec(NamedTuple):
    """A table, one row per line of a result file. ``columns``: (header, template) with the
    line's fields (``str.format``). The fields are a line's ``key=value`` pairs (lines that
    start with ``kind``), or, with ``pattern``, the named groups of the lines it matches.
    ``labels``: a ``label`` field from the value of the row's first field. ``only``: the lines
    whose fields have these values (the others are not rows)."""
    columns: Sequence[Tuple[str, str]]
    kind: str = "RESULT"
    pattern: Optional[str] = None
    labels: Optional[Mapping[str, str]] = None
    only: Optional[Mapping[str, str]] = None


TABLES: Dict[str, TableSpec] = {
    # bench/verify's RESULT lines, one row per suite.
    "suites": TableSpec(columns=(
        ("suite", "{suite}"), ("docked", "{success}"), ("95 % CI low", "{ci95_low} %"),
        ("lateral mm p50 / p99", "{lateral_mm_p50} / {lateral_mm_p99}"),
        ("yaw deg p50 / p99", "{yaw_deg_p50} / {yaw_deg_p99}"), ("dock s p50", "{dock_s_p50}"),
        ("rtf", "{rtf}"))),
    # bench/calibrate_mount's contact check: its "uncalibrated:" and "calibrated:" lines.
    "mount_contact": TableSpec(
        columns=(("", "{label}"), ("contact yaw (deg)", "{yaw}"), ("contact lateral (mm)", "{lateral}"),
                 ("docked", "{docked}")),
        pattern=r"^\s*(?P<name>uncalibrated|calibrated): docked (?P<docked>\S+), "
                r"contact yaw (?P<yaw>.+?) deg, lateral (?P<lateral>.+?) mm$",
        labels={"uncalibrated": "URDF as shipped, camera 2 deg / 5 mm off",
                "calibrated": "calibrated from 10 cycles"}),
    # bench/calibrate_mount's trials: one "trial N: true ... estimate ... (error ...)" line each.
    "mount_trials": TableSpec(
        columns=(("trial", "{trial}"), ("camera off its URDF mount", "{true_deg} deg / {true_mm} mm"),
                 ("docked", "{docked}"), ("estimate", "{est_deg} deg / {est_mm} mm"),
                 ("error", "{err_deg} deg / {err_mm} mm"), ("sigma", "{sigma_deg} deg / {sigma_mm} mm")),
        pattern=r"^trial (?P<trial>\d+): true (?P<true_deg>\S+) deg / (?P<true_mm>\S+) mm, (?P<docked>\S+) docked: "
                r"estimate (?P<est_deg>\S+) deg / (?P<est_mm>\S+) mm \(error (?P<err_deg>\S+) deg, "
                r"(?P<err_mm>\S+) mm sideways, .*?sigma (?P<sigma_deg>\S+) deg, (?P<sigma_mm>\S+) mm;"),
    # bench/guidance_table's RESULT lines of the variants with the behaviours beyond the thesis.
    "guidance_extended": TableSpec(
        columns=(("variant", "{variant}"), ("suite", "{suite}"), ("docked", "{success}"),
                 ("lateral mm p50 / p99", "{lateral_mm_p50} / {lateral_mm_p99}"),
                 ("yaw deg p50 / p99", "{yaw_deg_p50} / {yaw_deg_p99}"), ("dock s p50", "{dock_s_p50}")),
        only={"behaviour": "extended"}),
    # bench/station_manager's RESULT line, one row per run.
    "station_manager": TableSpec(
        columns=(("requests/s", "{rps}"), ("reserve ms p50 / p95", "{reserve_ms_p50} / {reserve_ms_p95}"),
                 ("release ms p50", "{release_ms_p50}"),
                 ("burst of 100 new: slowest ms", "{burst_reserve_ms_max}"),
                 ("burst of 100 connected: slowest ms", "{burst_warm_reserve_ms_max}"),
                 ("map cost ms", "{map_cost_ms}"), ("errors", "{errors}"), ("violations", "{violations}")),
        kind="RESULT station_manager"),
}

RENDERINGS = ("lines", "verbatim") + tuple(f"table:{name}" for name in TABLES)


class Block(NamedTuple):
    """A marked block of a doc: the lines [start, end) of its content, between its markers."""
    line: int           # 1-based line of the opening marker
    file: str
    render: str
    start: int          # index of the first content line
    end: int            # index of the closing marker


def results_dir() -> str:
    return package_file("docs", "results")


def doc_paths() -> List[str]:
    """README.md and docs/*.md (docs/parameters.md has its own generator and no blocks)."""
    docs = sorted(glob.glob(os.path.join(package_file("docs"), "*.md")))
    return [package_file("README.md")] + [p for p in docs if os.path.basename(p) != "parameters.md"]


def read_result(path: str) -> List[str]:
    """A saved result file's lines, without comments and blank lines. Its first line must be the
    comment that says which command made it, and when."""
    try:
        with open(path) as handle:
            lines = handle.read().splitlines()
    except OSError as error:
        raise FiguresError(f"cannot read {path}: {error.strerror}") from error
    if not lines or not lines[0].startswith("# ") or len(lines[0]) < 4:
        raise FiguresError(f"{path}: the first line must be a comment '# COMMAND   (DATE, ...)' "
                           "saying what produced the file")
    body = [line.rstrip() for line in lines[1:] if line.strip() and not line.startswith("#")]
    if not body:
        raise FiguresError(f"{path}: no result lines after the comments")
    return body


def fields_of(line: str) -> Dict[str, str]:
    """``RESULT a=1 b=x`` -> ``{"a": "1", "b": "x"}``."""
    return dict(_FIELD.findall(line))


def _row(cells) -> str:
    """A markdown table row: ``| a | b |``, an empty cell ``| |``."""
    return "|" + "|".join(f" {cell} " if cell else " " for cell in cells) + "|"


def render_table(spec: TableSpec, lines: Sequence[str], where: str) -> List[str]:
    rows = []
    for line in lines:
        if spec.pattern is not None:
            match = re.match(spec.pattern, line)
            if not match:
                continue
            values = match.groupdict()
        else:
            if not line.startswith(spec.kind + " "):
                continue
            values = fields_of(line)
        if spec.only and any(values.get(k) != v for k, v in spec.only.items()):
            continue
        if spec.labels is not None:
            first = next(iter(values.values()), "")
            values["label"] = spec.labels.get(first, first)
        try:
            rows.append(_row(template.format(**values) for _, template in spec.columns))
        except KeyError as error:
            raise FiguresError(f"{where}: the line {line!r} has no field {error.args[0]!r} "
                               "that the table needs") from None
    if not rows:
        raise FiguresError(f"{where}: no line of the result file fits the table")
    header = _row(name for name, _ in spec.columns)
    rule = "|" + "---|" * len(spec.columns)
    return [header, rule] + rows


def render(file: str, rendering: str, folder: Optional[str] = None, where: str = "") -> List[str]:
    """The content lines of a block showing result ``file`` (a name in ``folder``, default
    docs/results) by ``rendering``."""
    folder = folder or results_dir()
    where = where or file
    path = os.path.join(folder, file)
    if os.path.basename(file) != file or not os.path.isfile(path):
        known = ", ".join(sorted(os.listdir(folder))) if os.path.isdir(folder) else "none"
        raise FiguresError(f"{where}: unknown result file {file!r}: no {path} (saved results: {known})")
    lines = read_result(path)
    if rendering == "lines":
        return ["```"] + lines + ["```"]
    if rendering == "verbatim":
        return lines
    if rendering.startswith("table:") and rendering[len("table:"):] in TABLES:
        return render_table(TABLES[rendering[len("table:"):]], lines, where)
    raise FiguresError(f"{where}: unknown rendering {rendering!r} (one of: {', '.join(RENDERINGS)})")


def blocks(lines: Sequence[str], name: str) -> List[Block]:
    """The marked blocks of a doc's lines (``name``: the doc, for errors)."""
    found: List[Block] = []
    open_at = None
    for index, line in enumerate(lines):
        begin, end = BEGIN.match(line), END.match(line)
        if begin:
            if open_at is not None:
                raise FiguresError(f"{name}:{index + 1}: a figures block opens inside the one of line {open_at[0] + 1}")
            open_at = (index, begin.group("file"), begin.group("render") or "lines")
        elif end:
            if open_at is None:
                raise FiguresError(f"{name}:{index + 1}: <!-- /figures --> without its opening marker")
            found.append(Block(open_at[0] + 1, open_at[1], open_at[2], open_at[0] + 1, index))
            open_at = None
        elif line.lstrip().startswith("<!-- figures"):
            raise FiguresError(f"{name}:{index + 1}: a figures marker must read "
                               "'<!-- figures: FILE [RENDERING] -->'")
    if open_at is not None:
        raise FiguresError(f"{name}:{open_at[0] + 1}: the figures block is not closed by <!-- /figures -->")
    return found


def rewrite(text: str, name: str, folder: Optional[str] = None) -> Tuple[str, List[Block]]:
    """(the doc's text with every block written from its result file, the blocks that were stale)."""
    lines = text.split("\n")
    stale = []
    out: List[str] = []
    last = 0
    for block in blocks(lines, name):
        fresh = render(block.file, block.render, folder, f"{name}:{block.line}")
        out += lines[last:block.start] + fresh
        if lines[block.start:block.end] != fresh:
            stale.append(block)
        last = block.end
    out += lines[last:]
    return "\n".join(out), stale


def used_results(paths: Sequence[str]) -> List[str]:
    """The result files the docs at ``paths`` show."""
    used = []
    for path in paths:
        with open(path) as handle:
            used += [b.file for b in blocks(handle.read().split("\n"), path)]
    return used


def _name(path: str) -> str:
    return os.path.relpath(os.path.realpath(path))


def main(argv: Optional[Sequence[str]] = None, paths: Optional[Sequence[str]] = None,
         folder: Optional[str] = None) -> int:
    """--write / --check over ``paths`` (default: README.md and docs/*.md) from ``folder``
    (default docs/results). Exit 1: --check found a stale block; 2: a block cannot be written."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    action = parser.add_mutually_exclusive_group(required=True)
    action.add_argument("--write", action="store_true", help="rewrite the stale blocks")
    action.add_argument("--check", action="store_true", help="exit 1 naming each stale block")
    args = parser.parse_args(argv)
    stale_any = False
    for path in paths if paths is not None else doc_paths():
        with open(path) as handle:
            text = handle.read()
        try:
            fresh, stale = rewrite(text, _name(path), folder)
        except FiguresError as error:
            print(f"doc_figures: {error}", file=sys.stderr)
            return 2
        for block in stale:
            stale_any = True
            if args.check:
                print(f"{_name(path)}:{block.line}: the figures block of {block.file} differs from "
                      f"docs/results/{block.file}: run python3 -m leela_docking.analysis.doc_figures --write",
                      file=sys.stderr)
        if args.write and stale:
            with open(path, "w") as handle:
                handle.write(fresh)
            print(f"wrote {_name(path)} ({', '.join(b.file for b in stale)})")
    return 1 if args.check and stale_any else 0


if __name__ == "__main__":
    sys.exit(main())
