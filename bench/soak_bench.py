"""bench/soak's measurement (run it through ``bash bench/soak``; see that file).

Starts the headless simulation with its test loop (leela_docking_simulation.launch headless:=true
cycles:=N results_file:=...) on a master of its own, and while the loop runs dock -> charge ->
undock cycles, samples every process of the graph: the nodes the master lists (found afresh at
each sample, so nodes other launch files add are measured too), plus rosmaster and roslaunch.
A node's pid comes from its XML-RPC API (getPid) once; later samples only read /proc/<pid>
(VmRSS, Threads, the fd folder) and check the process' start time, so the measurement does not
open connections to the nodes it measures. A node that is gone, unreachable or another process at
a later sample died (a respawn is a death); roslaunch's own "process has died" lines count too.

Samples: one when the graph is up (cycle 0), then after every ``--sample-every`` cycles, on the
test loop's per-cycle line. Growth is from the first sample at or after the warm-up cycle to each
node's last sample. The cycle results come from the test loop's results file (results_file).
The analysis is leela_docking.analysis.soak (pure, unit-tested).
"""
from __future__ import annotations

import argparse
import json
import os
import queue
import signal
import statistics
import subprocess
import sys
import threading
import time
import xmlrpc.client
from typing import Dict, List, Optional, Tuple

from ros_xmlrpc import free_port, ros_call  # bench/ros_xmlrpc.py, beside this script

from leela_docking.analysis import soak

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
CALLER = "/soak_bench"
TESTING_NODE = "/leela_docking_testing"
MAX_ERROR_LINES = 20


def call(uri: str, method: str, *args, timeout: float = 5.0):
    """One XML-RPC call to ``uri`` as this bench (ros_xmlrpc.ros_call)."""
    return ros_call(uri, method, CALLER, *args, timeout=timeout)


class Sampler:
    """Finds the graph's processes and reads their /proc entries."""

    def __init__(self, master_uri: str, launch_pid: int):
        self.master_uri = master_uri
        self.launch_pid = launch_pid
        self.known: Dict[str, Tuple[int, int]] = {}     # name -> (pid, starttime)

    def node_names(self) -> Optional[List[str]]:
        """Every node the master knows (publishers, subscribers, service providers), as
        ``rosnode list`` finds them; None when the master does not answer."""
        try:
            state = call(self.master_uri, "getSystemState")
        except (OSError, RuntimeError, xmlrpc.client.Error):
            return None
        names = set()
        for kind in state:
            for _topic, nodes in kind:
                names.update(nodes)
        return sorted(names)

    def _resolve(self, name: str) -> Optional[int]:
        try:
            if name == "rosmaster":
                return int(call(self.master_uri, "getPid"))
            if name == "roslaunch":
                return self.launch_pid
            uri = call(self.master_uri, "lookupNode", name)
            return int(call(uri, "getPid"))
        except (OSError, RuntimeError, ValueError, xmlrpc.client.Error):
            return None

    def _current(self, name: str) -> bool:
        """The process known for ``name`` still runs (same pid and start time)."""
        if name not in self.known:
            return False
        pid, start = self.known[name]
        st = soak.read_proc(pid)
        return st is not None and st.starttime == start

    def _refresh(self, name: str) -> bool:
        """Asks the node for its pid again; False when it does not answer."""
        pid = self._resolve(name)
        st = soak.read_proc(pid) if pid else None
        if st is None:
            self.known.pop(name, None)
            return False
        self.known[name] = (pid, st.starttime)
        return True

    def sample(self, tracker: soak.GraphTracker, cycle: int, t: float) -> Optional[List[str]]:
        """One sample of every process; the graph's node names, or None when the master is gone.
        The pid is asked once (and again only when that process is gone); rospy's XML-RPC server
        keeps a thread and a socket per connection until it sees the client close, so after its
        calls (the master's getSystemState at every sample) the bench waits a moment before it
        counts threads and fds."""
        names = self.node_names()
        if names is None:
            return None
        processes = ["rosmaster", "roslaunch"] + names
        stale = [name for name in processes if not self._current(name)]
        for name in stale:
            self._refresh(name)
        time.sleep(0.3)        # the master's handler thread for getSystemState, too
        for name in processes:
            known = self.known.get(name)
            st = soak.read_proc(known[0]) if known else None
            if st is not None and st.starttime != known[1]:
                st = None                      # replaced since it was asked
            tracker.observe(name, st, cycle, t)
        tracker.missing(names, cycle, t)
        return names


def reader(stream, lines: "queue.Queue[Optional[str]]", log) -> None:
    for line in iter(stream.readline, ""):
        log.write(line)
        log.flush()
        lines.put(line.rstrip("\n"))
    lines.put(None)


def stop(proc: subprocess.Popen) -> None:
    """roslaunch stops its nodes on SIGINT; escalate when it does not."""
    for sig, wait in ((signal.SIGINT, 30.0), (signal.SIGTERM, 10.0)):
        if proc.poll() is not None:
            return
        proc.send_signal(sig)
        try:
            proc.wait(wait)
            return
        except subprocess.TimeoutExpired:
            pass
    try:
        os.killpg(proc.pid, signal.SIGKILL)    # the session the bench started for roslaunch
    except ProcessLookupError:
        pass
    proc.wait()


def git_commit() -> str:
    try:
        return subprocess.run(["git", "-C", REPO, "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return ""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="bash bench/soak", description="dock -> charge -> undock soak: memory and "
                                 "file descriptors of every node of the simulation graph")
    ap.add_argument("--cycles", type=int, default=1000, help="cycles to run (default %(default)s)")
    ap.add_argument("--warmup", type=int, help="cycles before the baseline sample (default: a third of the "
                    "cycles, 1 to 10)")
    ap.add_argument("--sample-every", type=int, default=1, help="sample after every K cycles (default %(default)s)")
    ap.add_argument("--progress-every", type=int, help="a progress line every K cycles (default 1 up to 200 "
                    "cycles, else 10); failed cycles are always shown")
    ap.add_argument("--seed", type=int, help="simulation seed (launch default 0)")
    ap.add_argument("--camera", choices=("fake", "rendered"), help="launch default fake")
    ap.add_argument("--real-time-factor", type=float, help="launch default 4 (fake camera), 1 (rendered)")
    ap.add_argument("--charge-time", type=float, help="s (sim) in the station, launch default 5")
    ap.add_argument("--stall-timeout", type=float, default=900.0,
                    help="s (wall) without a finished cycle before the run is declared hung (default %(default)s)")
    ap.add_argument("--out", help="output folder (default .ws/bench/soak-DATE-TIME)")
    ap.add_argument("launch_args", nargs="*", metavar="NAME:=VALUE", help="more roslaunch arguments")
    args = ap.parse_args(argv)
    if args.cycles < 1:
        ap.error("--cycles must be >= 1")
    if args.sample_every < 1:
        ap.error("--sample-every must be >= 1")
    bad = [a for a in args.launch_args if ":=" not in a]
    if bad:
        ap.error(f"launch arguments must be NAME:=VALUE: {' '.join(bad)}")
    n = args.cycles
    warmup = soak.default_warmup(n) if args.warmup is None else max(0, min(args.warmup, soak.end_cycle_of(n)))
    progress_every = args.progress_every or (1 if n <= 200 else 10)
    end_cycle = soak.end_cycle_of(n)

    out = os.path.abspath(args.out or os.path.join(REPO, ".ws", "bench", time.strftime("soak-%Y%m%d-%H%M%S")))
    os.makedirs(out, exist_ok=True)
    cycles_file = os.path.join(out, "cycles.json")
    json_file = os.path.join(out, "soak.json")
    png_file = os.path.join(out, "soak.png")
    log_file = os.path.join(out, "roslaunch.log")
    for stale in (cycles_file, json_file, png_file):
        if os.path.exists(stale):
            os.remove(stale)

    port = free_port()
    master_uri = f"http://127.0.0.1:{port}"
    env = dict(os.environ, ROS_MASTER_URI=master_uri, ROS_HOSTNAME="127.0.0.1")
    launch = ["headless:=true", f"cycles:={n}", f"results_file:={cycles_file}"]
    for name, value in (("seed", args.seed), ("camera", args.camera), ("real_time_factor", args.real_time_factor),
                        ("charge_time", args.charge_time)):
        if value is not None:
            launch.append(f"{name}:={value}")
    launch += args.launch_args
    cmd = ["roslaunch", "-p", str(port), "leela_docking", "leela_docking_simulation.launch"] + launch
    print(f"soak: {n} cycles, growth from the sample after cycle {warmup} (warm-up) to the one after cycle "
          f"{end_cycle}, samples every {args.sample_every} cycle(s), master on port {port}", flush=True)
    if end_cycle <= warmup:
        print(f"soak: note: with {n} cycle(s) the warm-up and end samples are the same: growth is 0 by "
              f"construction (run 3 or more)", flush=True)
    print(f"soak: {' '.join(cmd)}", flush=True)
    print(f"soak: output in {out}", flush=True)

    t0 = time.monotonic()
    log = open(log_file, "w")
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                            env=env, text=True, errors="replace", bufsize=1, start_new_session=True)
    lines: "queue.Queue[Optional[str]]" = queue.Queue()
    threading.Thread(target=reader, args=(proc.stdout, lines, log), daemon=True).start()
    tracker = soak.GraphTracker()
    sampler = Sampler(master_uri, proc.pid)

    done = ok = 0
    cycle_times: List[float] = []
    started = False            # the cycle-0 sample is taken
    last_names: Optional[List[str]] = None
    next_poll = time.monotonic() + 2.0
    last_cycle_at = time.monotonic()
    errors = 0
    problems: List[str] = []   # why the run is not clean (exit 1)
    finished = False           # the test loop printed its RESULT or its last cycle
    interrupted = False

    def note(text):
        problems.append(text)
        print(f"soak: {text}", flush=True)

    try:
        while True:
            try:
                line = lines.get(timeout=1.0)
            except queue.Empty:
                line = ""
            if line is None:
                break
            now = time.monotonic()
            t = now - t0
            if not started and now >= next_poll:
                # The start sample once the test loop has registered and the node list holds still.
                names = sampler.node_names()
                if names and TESTING_NODE in names and names == last_names:
                    sampler.sample(tracker, 0, t)
                    started = True
                    print(f"soak: graph up after {soak.format_duration(t)}: {len(names)} nodes: {' '.join(names)}",
                          flush=True)
                last_names, next_poll = names, now + 2.0
            if not finished and now - last_cycle_at > args.stall_timeout:
                note(f"no cycle finished in {args.stall_timeout:.0f} s: the run hangs; stopping it")
                break
            if not line:
                continue
            plain = soak.strip_ansi(line)
            c = soak.parse_cycle_line(plain)
            if c is not None:
                done, last_cycle_at = c.n, now
                ok += c.ok
                cycle_times.append(round(t, 2))
                if c.n >= n:
                    # The test loop exits now and the launch stops every node: no deaths from here
                    # on (this last sample races that shutdown and only goes into the JSON).
                    finished = True
                    tracker.live = False
                if c.n % args.sample_every == 0 or c.n in (warmup, end_cycle) or c.n >= n:
                    if sampler.sample(tracker, c.n, t) is not None:
                        started = True
                if not c.ok:
                    print(f"soak: {plain}", flush=True)
                if c.n % progress_every == 0 or c.n >= n:
                    since = (1, cycle_times[0]) if len(cycle_times) > 1 else None
                    worst = soak.running_worst(tracker, warmup, end_cycle)
                    print(soak.progress_line(done, n, ok, t, since, worst), flush=True)
                if c.n % 100 == 0:      # a checkpoint, in case the run is killed
                    s = soak.summarize(tracker, n, done, ok, warmup)
                    soak.write_json(json_file, dict(soak.results_json(s, tracker, {"partial": True}),
                                                    cycle_times=cycle_times))
                continue
            if soak.is_result_line(plain):
                finished = True
                tracker.live = False
                print(f"soak: test loop: {plain}", flush=True)
                continue
            ev = soak.parse_roslaunch_event(plain)
            if ev is not None:
                if ev.kind == "restarting":
                    print(f"soak: roslaunch restarts {ev.node}", flush=True)
                elif not finished:
                    tracker.reported_death(ev.node)
                    note(f"{ev.node} {'(required) ' if ev.kind == 'required' else ''}"
                         f"{'finished' if ev.kind == 'finished' else 'died'}"
                         f"{'' if ev.exit_code is None else f' with exit code {ev.exit_code}'} after cycle {done}")
                continue
            if "[ERROR]" in plain or "[FATAL]" in plain or "Traceback" in plain:
                errors += 1
                if errors <= MAX_ERROR_LINES:
                    print(f"soak: roslaunch: {plain}", flush=True)
                elif errors == MAX_ERROR_LINES + 1:
                    print(f"soak: more errors are in {log_file}", flush=True)
    except KeyboardInterrupt:
        interrupted = True
        problems.append(f"interrupted after cycle {done}")
        print(f"\nsoak: interrupted after cycle {done}: stopping the simulation", flush=True)
    finally:
        try:
            proc.wait(60.0 if finished else 0.1)
        except subprocess.TimeoutExpired:
            pass
        stop(proc)
        log.close()
    elapsed = time.monotonic() - t0

    records = None
    if os.path.exists(cycles_file):
        try:
            with open(cycles_file) as f:
                records = json.load(f)["cycles"]
        except (OSError, ValueError, KeyError) as error:
            note(f"results file {cycles_file} unreadable: {error}")
    if records is None:
        if not interrupted:
            note(f"the test loop wrote no results file: cycle counts from its output lines (see {log_file})")
        cycles_run, succeeded = done, ok
    else:
        cycles_run, succeeded = len(records), sum(soak.cycle_succeeded(r) for r in records)
    if cycles_run < n and not interrupted:
        note(f"only {cycles_run} of {n} cycles ran")
    if not started:
        note("the graph never came up (no sample)")

    s = soak.summarize(tracker, n, cycles_run, succeeded, warmup)
    missing = [name for name in s.unmeasured if soak.is_graph_node(name)]
    if missing:
        note(f"no sample after the warm-up of {', '.join(missing)}")
    if s.node_deaths:
        note(f"{s.node_deaths} node death(s) or respawn(s): "
             + ", ".join(f"{h.name} {h.deaths}" for h in tracker.nodes.values() if h.deaths))
    pace = [b - a for a, b in zip(cycle_times, cycle_times[1:])]
    meta = {"command": cmd, "cycles_requested": n, "warmup": warmup, "sample_every": args.sample_every,
            "out": out, "results_file": cycles_file, "roslaunch_log": log_file, "commit": git_commit(),
            "elapsed_s": round(elapsed, 1), "median_cycle_s": round(statistics.median(pace), 2) if pace else None,
            "complete": not problems, "problems": problems, "error_lines": errors}
    soak.write_json(json_file, dict(soak.results_json(s, tracker, meta), cycle_times=cycle_times))
    try:
        soak.plot_soak(tracker, warmup, s.end_cycle, png_file,
                       f"Soak: {cycles_run} dock-charge-undock cycles, RSS per node (warm-up: cycle {warmup})")
    except Exception as error:      # the plot is informative: say so, do not lose the results
        print(f"soak: could not plot: {error}", flush=True)

    print()
    print(soak.format_table(s, tracker))
    print()
    print(f"soak: {cycles_run}/{n} cycles in {soak.format_duration(elapsed)} "
          f"(median {meta['median_cycle_s'] if pace else '?'} s/cycle wall), {succeeded} docked and undocked; "
          f"growth from the sample after cycle {warmup} to the one after cycle {s.end_cycle}")
    print(f"soak: largest RSS growth {s.rss_growth_mb:+.2f} MB ({s.rss_node}), largest fd growth {s.fd_growth:+d}"
          f"{f' ({s.fd_node})' if s.fd_growth > 0 else ''}; rosmaster and roslaunch are tabled, not in RESULT")
    print(f"soak: {json_file}, {png_file}, cycles in {cycles_file}")
    if problems:
        print(f"soak: NOT A CLEAN RUN: {'; '.join(problems)}")
    print(soak.result_line(s), flush=True)
    if interrupted:
        return 130
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
