"""bench/verify's command line: draw a suite's runs, run them, report.

    bash bench/verify [--suite thesis|wide|faults|robot|all] [--runs N] [--camera fake|rendered]
                      [--guidance V] [--workers N] [--scheduler ADDRESS] [--replay RUN_ID]
                      [--out DIR] [--compare RESULTS_FILE]
                      [--sweep SECTION.FIELD=START:STOP:STEP | SECTION.FIELD=V1,V2,...]

Progress (with an ETA) goes to stderr; the report folder gets runs.jsonl (one record per run),
summary.md and the plots; the last line printed is the RESULT line (one per suite, the
combined one last for ``--suite all``). ``--sweep`` runs one suite once per value of one
parameter (sweep.py), the same runs for every value: a SWEEP line per value, sweep.md and
sweep.png in the report folder (each value's runs.jsonl in a sub-folder of it), the RESULT line
of all the runs last. Exit 0 after a correct evaluation (whatever the success rate: the figures
are the verdict), 2 for bad arguments or an unusable suite file, 1 when the evaluation itself
could not be done (e.g. an unreachable scheduler).
"""
from __future__ import annotations

import argparse
import datetime
import os
import sys
from typing import Any, Dict, List, Optional, Sequence

from ..core.guidance import VARIANTS as GUIDANCE_VARIANTS
from . import evaluation, report, runner, suites, sweep
from .evaluation import Progress, evaluate

DEFAULT_SUITES = ("thesis", "wide", "faults")
DEFAULT_OUT = evaluation.DEFAULT_OUT


def parse_args(argv: Optional[Sequence[str]] = None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="bench/verify", description=__doc__.split("\n\n")[0])
    ap.add_argument("--suite", default="wide",
                    help="a suite of config/verification/ (thesis, wide, faults), a suite file, or all")
    ap.add_argument("--runs", type=int, default=None, help="runs per suite (default: the suite file's)")
    ap.add_argument("--camera", default="fake", choices=suites.CAMERAS)
    ap.add_argument("--guidance", default=None, help=f"guidance variant {list(GUIDANCE_VARIANTS)} "
                                                    "(default: config/docking.yaml's)")
    ap.add_argument("--workers", type=int, default=None, help="local worker processes (default: CPUs)")
    ap.add_argument("--scheduler", default=None, help="a Dask distributed scheduler, e.g. tcp://host:8786")
    ap.add_argument("--replay", default=None, metavar="RUN_ID", help="run one run again, in-process")
    ap.add_argument("--ros", type=int, default=None, nargs="?", const=1, metavar="K",
                    help="also run K of the suite's runs through the ROS graph and compare; with "
                         "--replay: replay the run through the ROS graph (watch it with rviz)")
    ap.add_argument("--out", default=None, help=f"report folder (default: {DEFAULT_OUT}/<suite>-<time>)")
    ap.add_argument("--wall-limit", type=float, default=runner.WALL_LIMIT,
                    help="s of wall time a run may take before it is recorded as hung")
    ap.add_argument("--quiet", action="store_true", help="no progress lines")
    ap.add_argument("--compare", default=None, metavar="RESULTS_FILE",
                    help="a robot's records (JSON lines) beside a simulated run of the suite (compare.py)")
    ap.add_argument("--sweep", default=None, metavar="SECTION.FIELD=VALUES",
                    help="run the suite once per value of one parameter: START:STOP:STEP (STOP included "
                         "when on the grid) or V1,V2,...; SECTION one of " + ", ".join(sweep.SECTIONS) +
                         " (e.g. motor.linear_noise=0:0.04:0.01, docking.cruise_speed=0.1,0.15)")
    args = ap.parse_args(argv)
    if args.runs is not None and args.runs < 1:
        ap.error(f"--runs must be >= 1, got {args.runs}")
    if args.workers is not None and args.workers < 1:
        ap.error(f"--workers must be >= 1, got {args.workers}")
    if args.ros is not None and args.ros < 1:
        ap.error(f"--ros must be >= 1, got {args.ros}")
    if args.guidance is not None and args.guidance not in GUIDANCE_VARIANTS:
        ap.error(f"--guidance must be one of {list(GUIDANCE_VARIANTS)}, got {args.guidance!r}")
    return args


def _stations():
    return runner.package_files()["stations"]


def replay(args) -> int:
    """Run one run again from its record (the latest report having it) or from its suite;
    through the ROS graph with ``--ros``."""
    config, stored = find_run(args.replay, args)
    if args.ros:
        from . import ros_runner
        folder = os.path.join(args.out or DEFAULT_OUT, "replay-ros", args.replay)
        print(f"replay {args.replay} through the ROS graph (files in {folder}; watch with rviz: "
              f"roslaunch's master is on the port in {folder}/roslaunch.log)", file=sys.stderr)
        record = ros_runner.ros_run(config, keep=folder)
        stored = None
    else:
        record = runner.run_one(config, args.wall_limit)
    print(f"replay {args.replay}: {'docked' if record['success'] else 'failed'} "
          f"{record['result_name'] or record['failure']}: {record['message']}")
    for key in ("phase", "lateral_mm", "longitudinal_mm", "yaw_deg", "dock_time_s", "sim_time_s"):
        print(f"  {key}: {record[key]}")
    if stored is not None:
        same = comparable(stored) == comparable(record)
        print(f"replay {args.replay}: {'identical to' if same else 'DIFFERENT from'} the stored record")
        if not same:
            return 1
    return 0


def comparable(record: Dict[str, Any]) -> Dict[str, Any]:
    """A record without what legitimately differs between two executions (the wall time)."""
    return {k: v for k, v in record.items() if k not in ("wall_time_s", "traceback")}


def find_run(run_id: str, args):
    """(config, stored record or None) of ``run_id``: from a report's runs.jsonl (``--out``, else
    the newest report folder that has it), else drawn again from its suite."""
    folders = [args.out] if args.out else sorted(
        (os.path.join(DEFAULT_OUT, d) for d in os.listdir(DEFAULT_OUT)) if os.path.isdir(DEFAULT_OUT) else [],
        key=os.path.getmtime, reverse=True)
    suite_name, _, index = run_id.rpartition("-")
    for folder in folders:
        path = os.path.join(folder, f"{suite_name}_runs.jsonl")
        if os.path.exists(path):
            for record in report.read_jsonl(path):
                if record["run_id"] == run_id:
                    return record["config"], record
    if not suite_name or not index.isdigit():
        raise suites.SuiteError("--replay", f"{run_id!r} is not a run id (<suite>-<index>)")
    suite = suites.load_suite(suite_name, _stations())
    return suites.draw_runs(suite, 1, _stations(), args.camera, args.guidance, first=int(index))[0], None


def sweep_conflict(args) -> Optional[str]:
    """What --sweep cannot be used with, among the arguments given (None: nothing)."""
    for option, given in (("--replay", args.replay), ("--ros", args.ros), ("--compare", args.compare)):
        if given is not None:
            return f"--sweep cannot be used with {option}"
    if args.suite == "all":
        return "--sweep runs one suite (not --suite all)"
    return None


def _report_folder_and_executor(args: argparse.Namespace, label: str):
    """The report folder (``--out``, else ``verify-results/<label>-<time>``, made), the time
    stamp and the executor (``evaluation.choose_executor``); None, the error said, when the
    scheduler cannot be reached."""
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    out = args.out or os.path.join(DEFAULT_OUT, f"{label}-{stamp}")
    os.makedirs(out, exist_ok=True)
    try:
        return out, stamp, evaluation.choose_executor(args)
    except ConnectionError as error:
        print(f"verify: {error}", file=sys.stderr)
        return None


def run_sweep(args, argv: Optional[Sequence[str]]) -> int:
    """--sweep: the suite's runs once per value; SWEEP lines, sweep.md, sweep.png, RESULT."""
    try:
        plan = sweep.parse_sweep(args.sweep)
        suite = suites.load_suite(args.suite, _stations())
        runs = args.runs or suite["runs"]
        batches = sweep.configurations(plan, suite, runs, _stations(), args.camera, args.guidance)
    except ValueError as error:             # SweepError, SuiteError, ConfigError
        print(f"verify: {error}", file=sys.stderr)
        return 2
    name = suite["name"]
    prepared = _report_folder_and_executor(args, f"{name}-sweep-{plan.param}")
    if prepared is None:
        return 1
    out, stamp, pool = prepared
    values = [v for v, _ in batches]
    print(f"verify: suite {name}, --sweep {plan.param} over {len(values)} values "
          f"({', '.join(sweep.value_text(v) for v in values)}), {runs} runs each, camera {args.camera}, "
          f"on {pool.where}; report in {out}", file=sys.stderr, flush=True)
    progress = Progress(len(values) * runs, f"{name} --sweep {plan.param}", args.quiet)
    by_value: Dict[str, List[Dict[str, Any]]] = {sweep.value_text(v): [] for v in values}
    try:
        for record in runner.run_many([c for _, configs in batches for c in configs], pool.executor,
                                      args.wall_limit):
            by_value[sweep.value_text(record["config"]["sweep"]["value"])].append(record)
            progress.update(record)
    finally:
        pool.close()
    rows = []
    for value in values:
        records = sorted(by_value[sweep.value_text(value)], key=lambda r: r.get("config", {}).get("index", 0))
        folder = os.path.join(out, sweep.folder_name(plan, value))
        os.makedirs(folder, exist_ok=True)
        report.write_jsonl(os.path.join(folder, f"{name}_runs.jsonl"), records)
        rows.append((value, records, report.summarize(records)))
    everything = [r for _, records, _ in rows for r in records]
    total = report.summarize(everything)
    plot = os.path.join(out, "sweep.png")
    try:
        report.plot_sweep([float(v) for v, _, _ in rows], [s for _, _, s in rows], plot,
                          f"{name}: --sweep {plan.param} ({runs} runs per value)", plan.param)
    except Exception as error:  # a plotting problem is said, not fatal
        print(f"verify: could not plot the sweep: {error}", file=sys.stderr)
        plot = ""
    meta = {"command": "bash bench/verify " + " ".join(argv if argv is not None else sys.argv[1:]),
            "suite": name, "parameter": plan.param, "values": ", ".join(sweep.value_text(v) for v in values),
            "runs per value": f"{runs} (the same run ids, seeds and starts for every value)",
            "camera": args.camera, "guidance": args.guidance or "config/docking.yaml's",
            "executor": pool.where, "date": stamp,
            "records": f"<{plan.param}=VALUE>/{name}_runs.jsonl (replay: bash bench/verify --replay RUN_ID "
                       f"--out {out}/{plan.param}=VALUE)"}
    table = [(sweep.value_text(v), s) for v, _, s in rows]
    with open(os.path.join(out, "sweep.md"), "w") as f:
        f.write(report.sweep_markdown(f"bench/verify --sweep {plan.param}: suite {name}", plan.param, table,
                                      meta, plot))
    summaries = {f"{name} {plan.param}={v}": s for v, s in table}
    summaries[f"{name} (all values)"] = total
    with open(os.path.join(out, "summary.md"), "w") as f:
        f.write(report.markdown("bench/verify", summaries, meta, [plot] if plot else []))
    print(f"verify: sweep table {os.path.join(out, 'sweep.md')}", file=sys.stderr)
    for v, s in table:
        print(report.sweep_line(name, plan.param, v, s), flush=True)
    print(report.result_line(name, total), flush=True)
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = parse_args(argv)
    if args.sweep is not None:
        conflict = sweep_conflict(args)
        if conflict:
            print(f"verify: {conflict}", file=sys.stderr)
            return 2
        return run_sweep(args, argv)
    if args.compare:
        from . import compare
        return compare.main(args, argv if argv is not None else sys.argv[1:])
    try:
        if args.replay:
            return replay(args)
        names = list(DEFAULT_SUITES) if args.suite == "all" else [args.suite]
        for name in names:                       # refuse a bad suite before any run
            suite = suites.load_suite(name, _stations())
            # Every check a run makes (the values of the noise sections too): one world built.
            runner.build_world(suites.draw_runs(suite, 1, _stations(), args.camera, args.guidance)[0])
        if args.ros:
            from . import ros_runner
            for name in names:
                suite = suites.load_suite(name, _stations())
                for config in suites.draw_runs(suite, min(args.ros, args.runs or suite["runs"]), _stations()):
                    ros_runner.check_runnable(config)
    except (suites.SuiteError, ValueError) as error:
        print(f"verify: {error}", file=sys.stderr)
        return 2
    except RuntimeError as error:           # ros_runner.RosRunError
        print(f"verify: {error}", file=sys.stderr)
        return 2
    prepared = _report_folder_and_executor(args, args.suite)
    if prepared is None:
        return 1
    out, stamp, pool = prepared
    print(f"verify: suites {', '.join(names)}, camera {args.camera}, on {pool.where}; report in {out}",
          file=sys.stderr, flush=True)
    results = []
    try:
        for name in names:
            results.append(evaluate(name, args, pool.executor, out))
            pool = pool.renewed()                   # a worker died: a fresh pool for the next suite
    finally:
        pool.close()
    summaries = {r["name"]: r["summary"] for r in results}
    if len(results) > 1:
        summaries["all"] = report.summarize([rec for r in results for rec in r["records"]])
    meta = {"command": "bash bench/verify " + " ".join(argv if argv is not None else sys.argv[1:]),
            "camera": args.camera, "guidance": args.guidance or "config/docking.yaml's",
            "executor": pool.where, "date": stamp}
    with open(os.path.join(out, "summary.md"), "w") as f:
        f.write(report.markdown("bench/verify", summaries, meta, [p for r in results for p in r["plots"]]))
        for r in results:
            if "ros" in r:
                f.write(f"\n## {r['name']}: the same runs through the ROS graph (--ros)\n\n{r['ros']['table']}\n")
    print(f"verify: report {os.path.join(out, 'summary.md')}", file=sys.stderr)
    for name, s in summaries.items():
        for c, ids in s["failures"].items():
            print(f"failures {name} {c}: {len(ids)} (e.g. {', '.join(ids[:3])})")
    for r in results:
        if "ros" in r:
            a = r["ros"]
            print(f"--ros {r['name']}: the same {a['ros']['runs']} runs through the ROS graph\n{a['table']}")
            print(f"AGREEMENT suite={r['name']} runs={a['ros']['runs']} lockstep={a['lockstep']['success']}/"
                  f"{a['lockstep']['runs']} ros={a['ros']['success']}/{a['ros']['runs']} "
                  f"agree={'yes' if a['agree'] else 'no'}")
    for name, s in summaries.items():
        print(report.result_line(name, s), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
