"""One suite's evaluation, shared by bench/verify's own runs (cli.py) and --compare (compare.py):
the executor the runs go to, progress lines, the runs, their report files and the ROS check.
"""
from __future__ import annotations

import os
import sys
import time
from typing import Any, Dict, List, NamedTuple

from . import report, runner, suites

DEFAULT_OUT = os.path.normpath(os.path.join(runner.CONFIG_DIR, "..", "verify-results"))


class Pool(NamedTuple):
    """Where the runs go: ``executor`` None runs them in this process; ``client`` is a Dask
    client when a scheduler takes them; ``where`` says which, for the log."""

    executor: Any
    client: Any
    workers: int
    where: str

    def renewed(self) -> "Pool":
        """The same pool, or a fresh local one when a worker of this one died (a broken pool
        refuses every later run)."""
        if self.client is None and self.executor is not None and getattr(self.executor, "_broken", False):
            self.executor.shutdown()
            return self._replace(executor=runner.local_executor(self.workers))
        return self

    def close(self) -> None:
        if self.client is not None:
            self.client.close()
        elif self.executor is not None:
            self.executor.shutdown()


def choose_executor(args) -> Pool:
    """``--scheduler`` (Dask), else ``--workers`` (default: every CPU) local processes, or this
    process for one. ConnectionError for an unreachable scheduler."""
    if args.scheduler:
        client, executor = runner.dask_executor(args.scheduler)
        return Pool(executor, client, 0, (f"Dask scheduler {args.scheduler} "
                                          f"({len(client.scheduler_info().get('workers', {}))} workers)"))
    workers = args.workers or os.cpu_count() or 1
    if workers > 1:
        return Pool(runner.local_executor(workers), None, workers, f"{workers} local process(es)")
    return Pool(None, None, 1, "in-process")


def _stations():
    return runner.package_files()["stations"]


class Progress:
    """'done/total, success, rate, ETA' lines on stderr, at most every ``period`` s."""

    def __init__(self, total: int, label: str, quiet: bool = False, period: float = 5.0):
        self.total, self.label, self.quiet, self.period = total, label, quiet, period
        self.started = time.monotonic()
        self.last = -float("inf")
        self.done = self.ok = 0

    def update(self, record: Dict[str, Any]) -> None:
        self.done += 1
        self.ok += bool(record.get("success"))
        now = time.monotonic()
        if self.quiet or (now - self.last < self.period and self.done < self.total):
            return
        self.last = now
        elapsed = now - self.started
        eta = elapsed / self.done * (self.total - self.done)
        print(f"verify {self.label}: {self.done}/{self.total} runs, {self.ok} succeeded, "
              f"{elapsed:.0f} s elapsed, ETA {eta:.0f} s", file=sys.stderr, flush=True)


def evaluate(suite_name: str, args, executor, out: str) -> Dict[str, Any]:
    suite = suites.load_suite(suite_name, _stations())
    runs = args.runs or suite["runs"]
    configs = suites.draw_runs(suite, runs, _stations(), args.camera, args.guidance)
    progress = Progress(runs, suite["name"], args.quiet)
    records: List[Dict[str, Any]] = []
    for record in runner.run_many(configs, executor, args.wall_limit):
        records.append(record)
        progress.update(record)
    records.sort(key=lambda r: r.get("config", {}).get("index", 0))
    report.write_jsonl(os.path.join(out, f"{suite['name']}_runs.jsonl"), records)
    summary = report.summarize(records)
    try:
        plots = report.write_plots(records, out, suite["name"])
    except Exception as error:  # a plotting problem is said, not fatal
        print(f"verify: could not plot {suite['name']}: {error}", file=sys.stderr)
        plots = []
    result = {"name": suite["name"], "records": records, "summary": summary, "plots": plots}
    if args.ros:
        result["ros"] = ros_check(records[:args.ros], out, suite["name"], args.quiet)
    return result


def ros_check(lockstep: List[Dict[str, Any]], out: str, name: str, quiet: bool) -> Dict[str, Any]:
    """The same runs through the ROS graph, one roslaunch each; the agreement of both."""
    from . import ros_runner
    for record in lockstep:
        ros_runner.check_runnable(record["config"])
    progress = Progress(len(lockstep), f"{name} (ROS graph)", quiet, period=0.0)
    ros = []
    for record in lockstep:
        ros.append(ros_runner.ros_run(record["config"], keep=os.path.join(out, "ros", record["run_id"])))
        progress.update(ros[-1])
    report.write_jsonl(os.path.join(out, f"{name}_ros_runs.jsonl"), ros)
    result = ros_runner.agreement(lockstep, ros)
    result["table"] = ros_runner.agreement_table(result)
    return result
