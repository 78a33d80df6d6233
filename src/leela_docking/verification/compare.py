"""bench/verify --compare: a robot's cycles beside a simulated run of the same suite, one report.

    bash bench/verify --compare RESULTS_FILE [--suite S] [--runs N] [--workers N] [--out DIR] ...

RESULTS_FILE holds run records in JSON lines (cycles.records), as leela_docking_testing
writes them with ``~results_jsonl`` (leela_Docking_testing.launch on the robot; the ROS
simulation's records work too). Every line is checked first: a malformed one is named
(``FILE:LINE: ...``, exit 2) before any run starts. The suite is ``--suite``, else the one the
records name (leela_Docking_testing.launch: thesis). The suite is then run in the lockstep world
as ``bench/verify --suite S`` runs it, and the report folder gets:

- ``summary.md``: one table with a row for the compared records (named by their source: robot)
  and one for the simulated runs, plus a row pair per group both have (thesis: station1_B, the
  far point B; station2_DEF), the success rates' Wilson 95 % intervals and whether they
  overlap, where each side's errors at contact come from (the robot's from the docking core's
  station estimate, the simulation's from the ground truth), both sides' failure classes;
- ``compare_success_maps.png`` (the start poses by outcome, side by side) and
  ``compare_errors.png`` (the errors at contact, overlaid, as fractions of each side's docked
  runs), next to the suite's own plots and runs;
- ``compared_runs.jsonl`` (the records compared, as read) and ``<suite>_runs.jsonl``.

The last two lines printed are RESULT lines, one per side:
``RESULT side=robot suite=thesis runs=N success=K/N ci95_low=.. ... ci95_high=.. ci95_overlap=yes
alignment=station_estimate``, then ``side=simulated``. Intervals that overlap do not prove the
rates equal; intervals that do not overlap say the robot and the simulation differ (at 95 %).
"""
from __future__ import annotations

import argparse
import collections
import datetime
import os
import sys
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

from . import evaluation, report, runner, suites
from ..cycles.records import RecordError, read_records

SIMULATED = "simulated"
DEFAULT_SUITE = "thesis"


def suite_given(argv: Sequence[str]) -> Optional[str]:
    """The ``--suite`` of the command line, or None when it was not given (cli's default is
    for its own runs; a comparison follows the records)."""
    parser = argparse.ArgumentParser(add_help=False)
    parser.add_argument("--suite", default=None)
    known, _ = parser.parse_known_args(list(argv))
    return known.suite


def choose_suite(given: Optional[str], records: Sequence[Mapping[str, Any]]) -> Tuple[str, List[str]]:
    """(suite to simulate, warnings): ``given``, else the records' suite when they all name the
    same one that exists, else ``DEFAULT_SUITE``."""
    named = sorted({r["suite"] for r in records if r["suite"]})
    warnings = []
    if given:
        if named and named != [given]:
            warnings.append(f"the records are of suite(s) {', '.join(named)}, compared with suite {given}")
        return given, warnings
    if len(named) == 1 and os.path.exists(suites.suite_path(named[0])):
        return named[0], warnings
    warnings.append(f"the records name suite(s) {', '.join(named) or 'none'}: compared with suite "
                    f"{DEFAULT_SUITE}")
    return DEFAULT_SUITE, warnings


def side_name(records: Sequence[Mapping[str, Any]]) -> str:
    """The compared side's name: its records' source(s), e.g. robot."""
    return "+".join(sorted({r["source"] for r in records}))


def intervals_overlap(a: Mapping[str, Any], b: Mapping[str, Any]) -> bool:
    """Whether two summaries' Wilson 95 % intervals of the success rate overlap."""
    return a["ci95_low"] <= b["ci95_high"] and b["ci95_low"] <= a["ci95_high"]


def alignment_sources(records: Sequence[Mapping[str, Any]]) -> Dict[str, int]:
    """How many docked runs' errors come from each alignment source."""
    return dict(collections.Counter(r["alignment_source"] for r in records
                                    if r.get("success") and r.get("lateral_mm") is not None))


def common_groups(compared: Sequence[Mapping[str, Any]], simulated: Sequence[Mapping[str, Any]]) -> List[str]:
    """The groups both sides have, when the sides have more than one between them (otherwise a
    group's rows would repeat the overall ones)."""
    a = {r["group"] for r in compared if r["group"]}
    b = {r["group"] for r in simulated if r["group"]}
    return sorted(a & b) if len(a | b) > 1 else []


def comparison(compared: Sequence[Mapping[str, Any]], simulated: Sequence[Mapping[str, Any]]) -> Dict[str, Any]:
    """The figures of both sides: ``rows`` (table row name -> report.summarize summary, the
    overall pair first, then a pair per common group) and ``pairs`` (name, compared row,
    simulated row, overlap) for the overall and each group."""
    name = side_name(compared)
    rows: Dict[str, Dict[str, Any]] = {name: report.summarize(compared), SIMULATED: report.summarize(simulated)}
    pairs = [("all", name, SIMULATED, intervals_overlap(rows[name], rows[SIMULATED]))]
    for group in common_groups(compared, simulated):
        a, b = f"{name} {group}", f"{SIMULATED} {group}"
        rows[a] = report.summarize([r for r in compared if r["group"] == group])
        rows[b] = report.summarize([r for r in simulated if r["group"] == group])
        pairs.append((group, a, b, intervals_overlap(rows[a], rows[b])))
    return {"side": name, "rows": rows, "pairs": pairs,
            "alignment": {name: alignment_sources(compared), SIMULATED: alignment_sources(simulated)}}


def _pct(value: float) -> str:
    return report._f(100.0 * value, 1)


def markdown(c: Mapping[str, Any], meta: Mapping[str, Any], plots: Sequence[str] = ()) -> str:
    """summary.md: report.markdown's table of both sides (and their failures), then the success
    rates' intervals, whether they overlap, and where each side's errors come from."""
    # The failure classes once per side: the group rows' are a part of the overall rows'.
    rows = {k: (v if k in (c["side"], SIMULATED) else dict(v, failures={})) for k, v in c["rows"].items()}
    text = report.markdown("bench/verify --compare", rows, meta, plots)
    lines = ["", "## Success rates", "",
             "| runs | " + c["side"] + " | " + SIMULATED + " | Wilson 95 % intervals |", "|---|---|---|---|"]
    for label, a, b, overlap in c["pairs"]:
        ra, rb = c["rows"][a], c["rows"][b]
        lines.append(f"| {label} | {ra['success']}/{ra['runs']} ({_pct(ra['rate'])} %, "
                     f"{_pct(ra['ci95_low'])}-{_pct(ra['ci95_high'])} %) | {rb['success']}/{rb['runs']} "
                     f"({_pct(rb['rate'])} %, {_pct(rb['ci95_low'])}-{_pct(rb['ci95_high'])} %) | "
                     f"{'overlap' if overlap else 'DO NOT overlap'} |")
    lines += ["", "Intervals that do not overlap: the two success rates differ (95 %). Intervals that "
                  "overlap do not show them equal: with few robot runs the interval is wide.", "",
              "## Errors at contact", ""]
    for side, sources in c["alignment"].items():
        described = ", ".join(f"{n} from the {source.replace('_', ' ')}" for source, n in sorted(sources.items()))
        lines.append(f"- {side}: {described or 'no docked run with a measured alignment'}")
    lines += ["", "The station estimate is the docking core's own view of where it docked (base_link in "
                  "the station frame it estimated from the markers), not a measurement from outside: on "
                  "the robot it shows the remaining error of the approach, not that of the estimate."]
    head, sep, tail = text.partition("\n## Plots")
    return head.rstrip("\n") + "\n" + "\n".join(lines) + "\n" + (sep + tail if sep else "")


# -- plots ---------------------------------------------------------------------------------------

ERRORS = (("lateral_mm", "lateral at contact (mm)"), ("longitudinal_mm", "longitudinal at contact (mm)"),
          ("yaw_deg", "yaw at contact (deg)"))


def plot_success_maps(compared, simulated, names: Tuple[str, str], path: str, title: str) -> None:
    """The two sides' success maps side by side, on the same axes."""
    plt = report._pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(13, 6), sharex=True, sharey=True)
    for ax, records, name in zip(axes, (compared, simulated), names):
        report.draw_success_map(ax, records, f"{name} ({len(records)} runs)")
    report.save_figure(plt, fig, path, title)


def plot_error_histograms(compared, simulated, names: Tuple[str, str], path: str, title: str) -> None:
    """Each error at contact of both sides' docked runs, overlaid on the same bins, as fractions
    of each side's docked runs (the sides' run counts differ)."""
    import numpy as np
    plt = report._pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    for ax, (key, label) in zip(axes, ERRORS):
        sides = [[r[key] for r in records if r.get("success") and r.get(key) is not None]
                 for records in (compared, simulated)]
        every = [v for values in sides for v in values]
        if every:
            low, high = min(every), max(every)
            if high - low < 1e-9:
                low, high = low - 0.5, high + 0.5
            bins = np.linspace(low, high, 31)
            for values, name, colour in zip(sides, names, ("tab:orange", "tab:blue")):
                if values:
                    ax.hist(values, bins=bins, weights=np.full(len(values), 1.0 / len(values)),
                            color=colour, alpha=0.55, label=f"{name} ({len(values)})")
            ax.legend(fontsize=8)
        else:
            ax.text(0.5, 0.5, "no docked run", transform=ax.transAxes, ha="center")
        ax.set_xlabel(label)
        ax.set_ylabel("fraction of docked runs")
        ax.grid(alpha=0.3)
    report.save_figure(plt, fig, path, title)


def write_plots(compared, simulated, side: str, folder: str, suite: str) -> List[str]:
    names = (side, SIMULATED)
    paths = [os.path.join(folder, "compare_success_maps.png"), os.path.join(folder, "compare_errors.png")]
    plot_success_maps(compared, simulated, names, paths[0], f"{suite}: start poses by outcome, {side} and {SIMULATED}")
    plot_error_histograms(compared, simulated, names, paths[1],
                          f"{suite}: alignment at contact (docked runs), {side} and {SIMULATED}")
    return paths


# -- the command ----------------------------------------------------------------------------------

def result_line(side: str, suite: str, s: Mapping[str, Any], overlap: bool, sources: Mapping[str, int]) -> str:
    """The suite's RESULT line (report.result_line) for one side, with the interval's upper end,
    whether it overlaps the other side's and where the errors come from."""
    figures = report.result_line(suite, s)[len("RESULT "):]
    alignment = "+".join(sorted(sources)) or "none"
    return (f"RESULT side={side} {figures} ci95_high={report._f(100 * s['ci95_high'], 1)} "
            f"ci95_overlap={'yes' if overlap else 'no'} alignment={alignment}")


def main(args, argv: Sequence[str]) -> int:
    """bench/verify --compare (args: cli.parse_args's, argv: the command line)."""
    try:
        compared = read_records(args.compare)
        suite_name, warnings = choose_suite(suite_given(argv), compared)
        suite = suites.load_suite(suite_name, runner.package_files()["stations"])
    except (RecordError, suites.SuiteError, ValueError) as error:
        print(f"verify: {error}", file=sys.stderr)
        return 2
    if suite["mode"] != "cycle":
        warnings.append(f"suite {suite['name']} runs docking goals (mode {suite['mode']}); the test "
                        f"loop's records are full cycles")
    for warning in warnings:
        print(f"verify: {warning}", file=sys.stderr)
    side = side_name(compared)
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    out = args.out or os.path.join(evaluation.DEFAULT_OUT, f"compare-{suite['name']}-{stamp}")
    os.makedirs(out, exist_ok=True)
    try:
        pool = evaluation.choose_executor(args)
    except ConnectionError as error:
        print(f"verify: {error}", file=sys.stderr)
        return 1
    print(f"verify: {len(compared)} {side} record(s) of {args.compare} against suite {suite['name']}, "
          f"camera {args.camera}, on {pool.where}; report in {out}", file=sys.stderr, flush=True)
    try:
        simulated = evaluation.evaluate(suite_name, args, pool.executor, out)
    finally:
        pool.close()
    report.write_jsonl(os.path.join(out, "compared_runs.jsonl"), compared)
    c = comparison(compared, simulated["records"])
    try:
        plots = write_plots(compared, simulated["records"], side, out, suite["name"])
    except Exception as error:  # a plotting problem is said, not fatal
        print(f"verify: could not plot the comparison: {error}", file=sys.stderr)
        plots = []
    meta = {"command": "bash bench/verify " + " ".join(argv), "compared": os.path.abspath(args.compare),
            "suite": f"{suite['name']}: {suite['description']}", "camera": args.camera,
            "guidance": args.guidance or "config/docking.yaml's", "executor": pool.where, "date": stamp}
    with open(os.path.join(out, "summary.md"), "w") as f:
        f.write(markdown(c, meta, plots + simulated["plots"]))
    print(f"verify: report {os.path.join(out, 'summary.md')}", file=sys.stderr)
    for label, a, b, overlap in c["pairs"]:
        ra, rb = c["rows"][a], c["rows"][b]
        print(f"compare {label}: {side} {ra['success']}/{ra['runs']} [{_pct(ra['ci95_low'])}, {_pct(ra['ci95_high'])}] %, "
              f"{SIMULATED} {rb['success']}/{rb['runs']} [{_pct(rb['ci95_low'])}, {_pct(rb['ci95_high'])}] %: "
              f"the intervals {'overlap' if overlap else 'do not overlap'}")
    for name in (side, SIMULATED):
        for cls, ids in c["rows"][name]["failures"].items():
            print(f"failures {name} {cls}: {len(ids)} (e.g. {', '.join(ids[:3])})")
    overlap = c["pairs"][0][3]
    print(result_line(side, suite["name"], c["rows"][side], overlap, c["alignment"][side]))
    print(result_line(SIMULATED, suite["name"], c["rows"][SIMULATED], overlap, c["alignment"][SIMULATED]),
          flush=True)
    return 0
