"""bench/station_manager's measurement (run it through ``bash bench/station_manager``; see that file).

Starts ``station_manager.launch`` (robots r1 ... rR, R = max(8, clients), the stations of
config/stations.yaml, room 301's map, ``save_state`` into a fresh state file) with ``roslaunch -p
PORT`` on a free port, so roslaunch starts a master of its own there, and waits for the manager's
services. This process is then a rospy node calling them:

- probe: one client, 50 sequential reserve/release pairs (the unloaded latency), in a child
  process (so that the same probe can run against a second master later);
- pairs, persistent: ``--requests`` reserves from ``--clients`` threads, one robot each, each with
  a persistent ServiceProxy per service (one TCP connection per thread and service, opened by
  its first call: that first call includes the master lookup and the connection); a granted
  station is held ``--hold`` s, then released; NO_FREE_STATION is a refusal, any other code or
  an exception an error;
- pairs, a new connection per call (rospy's default, non-persistent ServiceProxy: each call looks
  the service up at the master and opens a connection);
- burst: ``--burst`` threads (robot i % R) released together by a barrier, one reserve each, on
  fresh persistent proxies (so each includes its lookup and connection: the worst burst), then
  the holders release; then the same burst again on the now connected proxies. A robot asking
  again for the station it holds gets its lease renewed (granted); two robots granted one station
  in a burst (nobody releases during it) are a violation.

Latencies are client side (time.perf_counter around the proxy call, in ms): they include the
client's own share of the two cores and its GIL. The invariant checks: (a) no two robots hold one
station at once, judged from the client-side intervals [reserve returned, release sent], which lie
inside the manager's hold (any overlap of two robots' intervals on a station is a violation);
(b) after the run every station is free on /station_manager/reservations (latched, read by a new
subscriber); (c) the state file parses and lists no lease. A manager that died (roslaunch says
so, or its pid changed: it respawns) fails the run.

With ``--no-map-compare`` off (default) a second manager with ``map_file:=""`` (straight distances)
is started afterwards on another master and the same probe timed: the difference of the reserve
medians is the path search's cost.
"""
from __future__ import annotations

import argparse
import json
import os
import random
import re
import signal
import subprocess
import sys
import threading
import time
import xmlrpc.client
from collections import Counter
from dataclasses import dataclass, field
from typing import Dict, List, NamedTuple, Optional, Sequence, Tuple

from ros_xmlrpc import free_port, ros_call  # bench/ros_xmlrpc.py, beside this script

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
MAP_FILE = os.path.join(REPO, "config", "map", "room301.yaml")
STATIONS_FILE = os.path.join(REPO, "config", "stations.yaml")
NODE = "/station_manager"
SERVICES = (f"{NODE}/reserve", f"{NODE}/release")
TOPIC = f"{NODE}/reservations"
CALLER = "/station_manager_bench"
# Points of the room near the stations (room301's approach point is at (0.66, -0.69),
# room301_middle's at (2.46, -0.5)), each jittered by up to +-0.15 m: all free, both approach
# points reachable by path on room301's map from every one.
POSE_CENTRES = ((0.9, -0.4), (2.8, -0.3), (0.9, -1.0), (2.8, -0.8))
POSE_JITTER = 0.15
ANSI = re.compile(r"\x1b\[[0-9;]*m")
MAX_SHOWN = 10


# -- small helpers -----------------------------------------------------------------------------
def xmlrpc_call(uri: str, method: str, *args, timeout: float = 5.0):
    """One XML-RPC call to ``uri`` as this bench (ros_xmlrpc.ros_call)."""
    return ros_call(uri, method, CALLER, *args, timeout=timeout)


def percentile(values: Sequence[float], q: float) -> Optional[float]:
    """The q-th percentile (0..100, linear between the closest ranks, as numpy's default)."""
    if not values:
        return None
    v = sorted(values)
    pos = (len(v) - 1) * q / 100.0
    lo = int(pos)
    hi = min(lo + 1, len(v) - 1)
    return v[lo] + (v[hi] - v[lo]) * (pos - lo)


def summary(values: Sequence[float]) -> Dict[str, Optional[float]]:
    return {"n": len(values), "p50": percentile(values, 50), "p95": percentile(values, 95),
            "max": max(values) if values else None}


def fmt(x: Optional[float], digits: int = 2) -> str:
    return "-" if x is None else f"{x:.{digits}f}"


def fmt_ms(values: Sequence[float]) -> str:
    s = summary(values)
    return f"p50 {fmt(s['p50'])}  p95 {fmt(s['p95'])}  max {fmt(s['max'])} ms  (n={s['n']})"


def code_name(code: int) -> str:
    from leela_docking.site.reservations import ReservationCode
    try:
        return ReservationCode(code).name
    except ValueError:
        return f"CODE_{code}"


def answer_text(answer) -> str:
    """A service answer's code name and message."""
    return f"{code_name(answer.code)}: {answer.message}"


class Timed(NamedTuple):
    """One timed service call (``timed``)."""
    answer: object                       # None when the call raised
    error: Optional[Exception]           # what it raised
    ms: Optional[float]                  # client side (time.perf_counter), None when it raised
    sent: float                          # time.monotonic() before the call
    back: float                          # time.monotonic() after it


def timed(call, *args) -> Timed:
    """``call(*args)`` timed; an exception is returned in Timed.error, not raised."""
    sent = time.monotonic()
    t0 = time.perf_counter()
    try:
        answer = call(*args)
    except Exception as error:  # the caller counts it
        return Timed(None, error, None, sent, time.monotonic())
    back = time.monotonic()
    return Timed(answer, None, (time.perf_counter() - t0) * 1e3, sent, back)


def map_size(path: str) -> str:
    """The size of a map_server yaml's map (and its pgm), "W x H cells of R m", as the manager loads it."""
    from leela_docking.site.paths import load_map_yaml
    grid = load_map_yaml(path)
    return f"{grid.width} x {grid.height} cells of {grid.resolution:g} m"


def poses(n: int, seed: int) -> List[Tuple[float, float, float]]:
    rng = random.Random(seed)
    out = []
    for i in range(n):
        cx, cy = POSE_CENTRES[i % len(POSE_CENTRES)]
        out.append((cx + rng.uniform(-POSE_JITTER, POSE_JITTER), cy + rng.uniform(-POSE_JITTER, POSE_JITTER),
                    rng.uniform(-3.14, 3.14)))
    return out


def read_proc(pid: int) -> Optional[Tuple[int, float, int, int]]:
    """(starttime ticks, cpu s (user + system), threads, ppid) of ``pid``, None when it is gone."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            stat = f.read()
        with open(f"/proc/{pid}/status") as f:
            status = f.read()
    except OSError:
        return None
    rest = stat[stat.rindex(")") + 2:].split()        # fields from the state (field 3) on
    ticks = os.sysconf("SC_CLK_TCK")
    threads = int(re.search(r"^Threads:\s+(\d+)", status, re.M).group(1))
    return int(rest[19]), (int(rest[11]) + int(rest[12])) / ticks, threads, int(rest[1])


# -- the ROS graph (roslaunch, its master and the manager) --------------------------------------
class Graph:
    """roslaunch -p PORT leela_docking station_manager.launch ...: start, watch, stop (all of it)."""

    def __init__(self, label: str, port: int, launch_args: List[str], log_path: str):
        self.label = label
        self.port = port
        self.master_uri = f"http://127.0.0.1:{port}"
        self.env = dict(os.environ, ROS_MASTER_URI=self.master_uri, ROS_HOSTNAME="127.0.0.1")
        self.cmd = ["roslaunch", "-p", str(port), "leela_docking", "station_manager.launch"] + launch_args
        self.log_path = log_path
        self.proc: Optional[subprocess.Popen] = None
        self.children: Dict[int, int] = {}              # pid -> start time, every process roslaunch started
        self.deaths: List[str] = []                     # roslaunch's "process has died" lines
        self.error_lines: List[str] = []                # [ERROR], [FATAL], Traceback
        self.warn_lines = 0
        self.info_lines = 0
        self.refusal_lines = 0                          # the INFO lines of NO_FREE_STATION/STATION_TAKEN
        self.started: Optional[float] = None            # time.monotonic() when start() returned
        self.run_log_dir: Optional[str] = None          # ROS_LOG_DIR/<run_id>
        self._reader: Optional[threading.Thread] = None

    def start(self) -> None:
        self._log = open(self.log_path, "w")
        # A session of its own: the terminal's Ctrl-C reaches the bench only, which stops it in order.
        self.proc = subprocess.Popen(self.cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, env=self.env, text=True, errors="replace",
                                     bufsize=1, start_new_session=True)
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        self.started = time.monotonic()

    def bring_up(self, timeout: float) -> None:
        """start(), wait_ready(timeout), scan_children()."""
        self.start()
        self.wait_ready(timeout)
        self.scan_children()

    def _read(self) -> None:
        for line in iter(self.proc.stdout.readline, ""):
            self._log.write(line)
            plain = ANSI.sub("", line.rstrip("\n"))
            if "process has died" in plain:
                self.deaths.append(plain)
            if "[ERROR]" in plain or "[FATAL]" in plain or "Traceback" in plain:
                self.error_lines.append(plain)
            elif "[WARN]" in plain:
                self.warn_lines += 1
            elif "[INFO]" in plain:
                self.info_lines += 1
                self.refusal_lines += " refused: " in plain      # nodes/station_manager log_refusal
            m = re.search(r"logging to (\S+)/roslaunch-[^/]*\.log", plain)
            if m:
                self.run_log_dir = m.group(1)
        self._log.flush()

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def scan_children(self) -> None:
        """Remembers every descendant of roslaunch: its nodes run in sessions of their own (setsid),
        so killing roslaunch's group does not reach them; stop() sees to each."""
        if not self.alive():
            return
        parents = {}
        for entry in os.listdir("/proc"):
            if entry.isdigit():
                st = read_proc(int(entry))
                if st is not None:
                    parents[int(entry)] = (st[3], st[0])
        todo = [self.proc.pid]
        while todo:
            parent = todo.pop()
            for pid, (ppid, start) in parents.items():
                if ppid == parent and pid not in self.children:
                    self.children[pid] = start
                    todo.append(pid)

    def wait_ready(self, timeout: float) -> None:
        """Until the master lists the manager's services and topic; RuntimeError when roslaunch
        ended, the manager died or the time is up."""
        deadline = time.monotonic() + timeout
        while True:
            if not self.alive():
                raise RuntimeError(f"roslaunch ended (exit code {self.proc.returncode}) before the manager "
                                   f"was up (see {self.log_path})")
            if self.deaths:
                raise RuntimeError(f"the manager died at start: {self.deaths[0]} (see {self.log_path})")
            try:
                for name in SERVICES:
                    xmlrpc_call(self.master_uri, "lookupService", name, timeout=2.0)
                topics = dict(xmlrpc_call(self.master_uri, "getPublishedTopics", "", timeout=2.0))
                if TOPIC in topics:
                    return
            except (OSError, RuntimeError, xmlrpc.client.Error):
                pass
            if time.monotonic() > deadline:
                raise RuntimeError(f"the manager's services did not come up in {timeout:.0f} s "
                                   f"(see {self.log_path})")
            time.sleep(0.2)

    def manager_pid(self) -> Optional[int]:
        try:
            return int(xmlrpc_call(xmlrpc_call(self.master_uri, "lookupNode", NODE), "getPid"))
        except (OSError, RuntimeError, ValueError, xmlrpc.client.Error):
            return None

    def stop(self) -> List[str]:
        """SIGINT to roslaunch (it stops its nodes and the master), SIGTERM and SIGKILL to its group
        if it does not end; then any process it had started that still runs (same pid and start
        time) gets SIGTERM, then SIGKILL, to its process group. What had to be killed."""
        killed: List[str] = []
        if self.proc is None:
            return killed
        self.scan_children()
        for sig, wait in ((signal.SIGINT, 30.0), (signal.SIGTERM, 10.0), (signal.SIGKILL, 5.0)):
            if self.proc.poll() is not None:
                break
            if sig != signal.SIGINT:
                killed.append(f"roslaunch ({sig.name})")
            try:
                if sig == signal.SIGINT:
                    self.proc.send_signal(sig)
                else:
                    os.killpg(self.proc.pid, sig)
            except ProcessLookupError:
                break
            try:
                self.proc.wait(wait)
            except subprocess.TimeoutExpired:
                pass
        for pid, start in sorted(self.children.items()):
            for sig in (signal.SIGTERM, signal.SIGKILL):
                st = read_proc(pid)
                if st is None or st[0] != start:
                    break
                killed.append(f"pid {pid} ({sig.name})")
                try:
                    os.killpg(os.getpgid(pid), sig)
                except (ProcessLookupError, PermissionError):
                    break
                for _ in range(50):
                    st = read_proc(pid)
                    if st is None or st[0] != start or _zombie(pid):
                        break
                    time.sleep(0.1)
        if self._reader is not None:
            self._reader.join(5.0)
        self._log.close()
        return killed


def listen_overflows() -> Optional[int]:
    """The kernel's count of connections dropped because a listen queue was full (whole machine)."""
    try:
        with open("/proc/net/netstat") as f:
            lines = f.read().splitlines()
    except OSError:
        return None
    for names, values in zip(lines[::2], lines[1::2]):
        if names.startswith("TcpExt:") and values.startswith("TcpExt:"):
            table = dict(zip(names.split()[1:], values.split()[1:]))
            if "ListenOverflows" in table:
                return int(table["ListenOverflows"])
    return None


def _zombie(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            stat = f.read()
    except OSError:
        return True
    return stat[stat.rindex(")") + 2] == "Z"


# -- the clients ---------------------------------------------------------------------------------
@dataclass
class Grant:
    """A granted reserve (time.monotonic(), s): sent at ``requested``, back at ``granted``, the
    release sent at ``release_sent``. The manager granted it after ``requested``, so its lease ran
    at least until ``requested + lease_timeout``: the robot surely held the station in
    [granted, ``end``], end = the earlier of release_sent and that (a lease not renewed lapses)."""

    phase: str
    robot: str
    station: str
    requested: float
    granted: float
    release_sent: float
    lease_timeout: float

    @property
    def end(self) -> float:
        return min(self.release_sent, self.requested + self.lease_timeout)

    @property
    def may_have_lapsed(self) -> bool:
        return self.release_sent > self.requested + self.lease_timeout


@dataclass
class PhaseResult:
    name: str
    wall_s: float = 0.0
    reserve_ms: List[float] = field(default_factory=list)
    release_ms: List[float] = field(default_factory=list)
    first_call_ms: List[float] = field(default_factory=list)     # each thread's first call
    later_reserve_ms: List[float] = field(default_factory=list)  # the reserves after it
    granted: int = 0
    refused: Counter = field(default_factory=Counter)
    errors: List[str] = field(default_factory=list)
    grants: List[Grant] = field(default_factory=list)
    lapsed: List[str] = field(default_factory=list)              # releases refused after a possible lapse
    manager_cpu_s: Optional[float] = None
    client_cpu_s: Optional[float] = None
    manager_threads: Optional[int] = None
    listen_overflows: Optional[int] = None                       # the machine's, over the phase
    requests: int = 0

    def reserved(self, robot: str, call: Timed, no_free_station: int) -> bool:
        """Records a reserve (the caller holds the phase's lock): its latency; granted (True),
        refused (NO_FREE_STATION), or an error (an exception, or a refusal with any other code)."""
        if call.error is not None:
            self.errors.append(f"reserve by {robot}: {call.error!r}")
            return False
        self.reserve_ms.append(call.ms)
        if call.answer.code == 0:
            self.granted += 1
            return True
        self.refused[code_name(call.answer.code)] += 1
        if call.answer.code != no_free_station:
            self.errors.append(f"reserve by {robot}: {answer_text(call.answer)}")
        return False

    def released(self, robot: str, station: str, call: Timed, may_have_lapsed: bool, not_holder: int) -> None:
        """Records a release (the caller holds the phase's lock): its latency; a NOT_HOLDER after a
        lease may have lapsed is a lapse, any other refusal or an exception an error."""
        what = f"release of '{station}' by {robot}"
        if call.error is not None:
            self.errors.append(f"{what}: {call.error!r}")
            return
        self.release_ms.append(call.ms)
        if call.answer.code != 0:
            lapsed = call.answer.code == not_holder and may_have_lapsed
            (self.lapsed if lapsed else self.errors).append(f"{what}: {answer_text(call.answer)}")


class Clients:
    """This process as a rospy node calling the manager's services."""

    def __init__(self, robots: List[str], hold: float, lease_timeout: float, seed: int, stop: threading.Event,
                 healthy):
        import rospy
        from leela_docking.srv import ReserveStation, StationLease
        self.rospy = rospy
        self.ReserveStation, self.StationLease = ReserveStation, StationLease
        self.NO_FREE_STATION = ReserveStation._response_class.NO_FREE_STATION
        self.NOT_HOLDER = ReserveStation._response_class.NOT_HOLDER
        self.robots, self.hold, self.lease_timeout = robots, hold, lease_timeout
        self.seed, self.stop = seed, stop
        self.healthy = healthy              # () -> "" while the graph is well, else what went wrong
        from geometry_msgs.msg import Pose2D
        self.Pose2D = Pose2D

    def proxies(self, persistent: bool):
        rospy = self.rospy
        return (rospy.ServiceProxy(SERVICES[0], self.ReserveStation, persistent=persistent),
                rospy.ServiceProxy(SERVICES[1], self.StationLease, persistent=persistent))

    def pairs(self, name: str, requests: int, clients: int, persistent: bool, progress) -> PhaseResult:
        """``requests`` reserves from ``clients`` threads (robot k each), each granted one held and
        released; started together by a barrier."""
        res = PhaseResult(name, requests=requests)
        lock = threading.Lock()
        left = [requests]
        done = [0]
        all_poses = poses(requests, self.seed)
        barrier = threading.Barrier(clients + 1)

        def worker(robot: str) -> None:
            reserve, release = self.proxies(persistent)
            first = True
            try:
                barrier.wait()
                while not self.stop.is_set():
                    with lock:
                        if left[0] == 0:
                            return
                        i = requests - left[0]
                        left[0] -= 1
                    x, y, theta = all_poses[i]
                    asked = timed(reserve, robot, self.Pose2D(x, y, theta), "")
                    with lock:
                        granted = res.reserved(robot, asked, self.NO_FREE_STATION)
                        if asked.error is None:
                            (res.first_call_ms if first else res.later_reserve_ms).append(asked.ms)
                    first = False
                    if granted:
                        time.sleep(self.hold)
                        station = asked.answer.station
                        freed = timed(release, robot, station)
                        grant = Grant(name, robot, station, asked.sent, asked.back, freed.sent,
                                      self.lease_timeout)
                        with lock:
                            res.grants.append(grant)
                            res.released(robot, station, freed, grant.may_have_lapsed, self.NOT_HOLDER)
                    with lock:
                        done[0] += 1
            except threading.BrokenBarrierError:
                pass
            finally:
                reserve.close()
                release.close()

        threads = [threading.Thread(target=worker, args=(self.robots[k % len(self.robots)],), daemon=True)
                   for k in range(clients)]
        for t in threads:
            t.start()
        res.wall_s = self._run(threads, barrier, lambda: done[0], requests, progress, name)
        return res

    def burst(self, name: str, n: int, proxies: List, progress) -> PhaseResult:
        """``n`` reserves at once (thread i: robot i % R, its own persistent proxy ``proxies[i]``),
        then every robot granted a station releases it once."""
        res = PhaseResult(name, requests=n)
        lock = threading.Lock()
        done = [0]
        all_poses = poses(n, self.seed + 1)
        barrier = threading.Barrier(n + 1)
        got: List[Tuple[str, str, float, float]] = []      # (robot, station, sent, returned)

        def worker(i: int) -> None:
            robot = self.robots[i % len(self.robots)]
            x, y, theta = all_poses[i]
            try:
                barrier.wait()
            except threading.BrokenBarrierError:
                return
            asked = timed(proxies[i], robot, self.Pose2D(x, y, theta), "")
            with lock:
                if res.reserved(robot, asked, self.NO_FREE_STATION):
                    got.append((robot, asked.answer.station, asked.sent, asked.back))
                done[0] += 1

        threads = [threading.Thread(target=worker, args=(i,), daemon=True) for i in range(n)]
        for t in threads:
            t.start()
        res.wall_s = self._run(threads, barrier, lambda: done[0], n, progress, name)
        # Nobody released during the burst: every (robot, station) granted (again: a robot asking
        # for the station it holds gets its lease renewed) is released once, after it; overlaps()
        # then finds a station granted to two robots, or a robot granted two stations.
        _, release = self.proxies(True)
        try:
            for robot, station in sorted({(r, s) for r, s, _, _ in got}):
                freed = timed(release, robot, station)
                ours = [Grant(name, robot, station, t_req, t_back, freed.sent, self.lease_timeout)
                        for r, s, t_req, t_back in got if (r, s) == (robot, station)]
                res.grants += ours
                res.released(robot, station, freed, all(g.may_have_lapsed for g in ours), self.NOT_HOLDER)
        finally:
            release.close()
        return res

    def _run(self, threads, barrier, done, total: int, progress, name: str) -> float:
        """Releases the barrier, waits for the threads (Ctrl-C stays deliverable), reports progress;
        the wall time from the barrier to the last thread."""
        barrier.wait(60.0)
        t0 = time.monotonic()
        next_report = t0 + 2.0
        deadline = t0 + max(300.0, total * 2.0)
        for t in threads:
            while t.is_alive():
                t.join(0.2)
                now = time.monotonic()
                if now >= next_report:
                    progress(f"{name}: {done()}/{total} requests, {now - t0:.1f} s")
                    next_report = now + 2.0
                trouble = self.healthy()
                if trouble:
                    self.stop.set()
                    raise RuntimeError(f"{name}: stopped after {done()}/{total} requests: {trouble}")
                if now > deadline:
                    self.stop.set()
                    raise RuntimeError(f"{name}: {done()}/{total} requests after {now - t0:.0f} s: the "
                                       f"manager does not answer")
        return time.monotonic() - t0


def overlaps(grants: List[Grant]) -> List[str]:
    """Two robots holding one station at once, or one robot holding two stations at once: their
    intervals [granted, end] (Grant.end) overlap. One line per (station or robot, pair, phase),
    with the number of overlapping interval pairs and the largest overlap."""
    found: Dict[Tuple[str, str, str, str], List[float]] = {}

    def sweep(groups: Dict[str, List[Grant]], differ, what: str) -> None:
        for key, gs in sorted(groups.items()):
            gs.sort(key=lambda g: g.granted)
            for i, a in enumerate(gs):
                for b in gs[i + 1:]:
                    if b.granted >= a.end:
                        break
                    if differ(a, b) and b.granted < b.end:
                        pair = tuple(sorted((f"{a.robot} in {a.station}", f"{b.robot} in {b.station}")))
                        found.setdefault((what, key) + pair, []).append(min(a.end, b.end) - b.granted)

    by_station: Dict[str, List[Grant]] = {}
    by_robot: Dict[str, List[Grant]] = {}
    for g in grants:
        by_station.setdefault(g.station, []).append(g)
        by_robot.setdefault(g.robot, []).append(g)
    sweep(by_station, lambda a, b: a.robot != b.robot, "station")
    sweep(by_robot, lambda a, b: a.station != b.station, "robot")
    return [f"{what} {key}: {a} and {b} at once ({len(v)} interval pair(s), up to {max(v) * 1e3:.2f} ms)"
            for (what, key, a, b), v in sorted(found.items())]


# -- the probe (a child process: a master of its own) ---------------------------------------------
def probe(k: int, seed: int) -> Dict:
    """k sequential reserve/release pairs by r1 on persistent proxies (this process' master)."""
    import rospy
    from geometry_msgs.msg import Pose2D
    from leela_docking.srv import ReserveStation, StationLease
    rospy.init_node("station_manager_bench_probe", anonymous=True, disable_signals=True)
    for name in SERVICES:
        rospy.wait_for_service(name, timeout=30.0)
    reserve = rospy.ServiceProxy(SERVICES[0], ReserveStation, persistent=True)
    release = rospy.ServiceProxy(SERVICES[1], StationLease, persistent=True)
    out = {"reserve_ms": [], "release_ms": [], "errors": [], "distance_m": []}
    for i, (x, y, theta) in enumerate(poses(k + 1, seed)):
        asked = timed(reserve, "r1", Pose2D(x, y, theta), "")
        if asked.error is not None:
            raise asked.error               # the child fails: run_probe reports it
        if asked.answer.code != 0:
            out["errors"].append(f"reserve: {answer_text(asked.answer)}")
            continue
        freed = timed(release, "r1", asked.answer.station)
        if freed.error is not None:
            raise freed.error
        if freed.answer.code != 0:
            out["errors"].append(f"release: {answer_text(freed.answer)}")
        if i == 0:
            continue                        # the first pair opens the connections: not counted
        out["reserve_ms"].append(asked.ms)
        out["release_ms"].append(freed.ms)
        out["distance_m"].append(asked.answer.distance)
    reserve.close()
    release.close()
    rospy.signal_shutdown("probe done")
    return out


def run_probe(graph: Graph, k: int, seed: int, note) -> Optional[Dict]:
    cmd = [sys.executable, os.path.abspath(__file__), "--probe-only", str(k), "--seed", str(seed)]
    try:
        cp = subprocess.run(cmd, env=graph.env, capture_output=True, text=True, timeout=120.0)
    except subprocess.TimeoutExpired:
        note(f"probe on {graph.label}: no answer in 120 s")
        return None
    for line in cp.stdout.splitlines():
        if line.startswith("PROBE "):
            data = json.loads(line[6:])
            for e in data["errors"]:
                note(f"probe on {graph.label}: {e}")
            return data
    note(f"probe on {graph.label} failed (exit {cp.returncode}): {(cp.stderr or cp.stdout).strip()[-500:]}")
    return None


# -- the end checks ------------------------------------------------------------------------------
def read_state_file(path: str) -> Tuple[Optional[Dict], str]:
    try:
        with open(path) as f:
            return json.load(f), ""
    except (OSError, ValueError) as error:
        return None, str(error)


def latched_reservations(timeout: float):
    import rospy
    from leela_docking.msg import StationReservations
    try:
        return rospy.wait_for_message(TOPIC, StationReservations, timeout=timeout)
    except rospy.ROSException:
        return None


# -- main ----------------------------------------------------------------------------------------
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="bash bench/station_manager",
                                 description="concurrent load on the real station_manager node")
    ap.add_argument("--requests", type=int, default=100,
                    help="reserves of the pairs phases (default %(default)s)")
    ap.add_argument("--clients", type=int, default=8,
                    help="client threads, one robot each (default %(default)s)")
    ap.add_argument("--hold", type=float, default=0.02,
                    help="s a granted station is held (default %(default)s)")
    ap.add_argument("--burst", type=int, default=100,
                    help="reserves released at once (default %(default)s; 0: none)")
    ap.add_argument("--lease-timeout", type=float, default=600.0,
                    help="s, the manager's lease_timeout (default %(default)s: longer than a phase may last, "
                         "so no lease lapses; a lapse is reported, and its hold ends there in check (a))")
    ap.add_argument("--probe", type=int, default=50,
                    help="sequential pairs of the probe (default %(default)s; 0: none)")
    ap.add_argument("--seed", type=int, default=1, help="of the robots' poses (default %(default)s)")
    ap.add_argument("--no-nonpersistent", action="store_true",
                    help="skip the phase with a new connection per call")
    ap.add_argument("--no-map-compare", action="store_true", help="skip the probe on a manager without a map")
    ap.add_argument("--out", help="output folder (default .ws/bench/station_manager-DATE-TIME)")
    ap.add_argument("--probe-only", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.probe_only is not None:
        print("PROBE " + json.dumps(probe(args.probe_only, args.seed)), flush=True)
        return 0
    if args.requests < 1 or args.clients < 1 or args.burst < 0 or args.probe < 0:
        ap.error("--requests and --clients must be >= 1, --burst and --probe >= 0")
    if not (args.hold >= 0.0 and args.lease_timeout > 0.0):
        ap.error("--hold must be >= 0 and --lease-timeout > 0")

    from leela_docking.core.station import StationDatabase
    stations = [s.name for s in StationDatabase.from_yaml_file(STATIONS_FILE)]
    robots = [f"r{i}" for i in range(1, max(8, args.clients) + 1)]
    out = os.path.abspath(args.out or os.path.join(REPO, ".ws", "bench",
                                                   time.strftime("station_manager-%Y%m%d-%H%M%S")))
    os.makedirs(out, exist_ok=True)
    state_file = os.path.join(out, "state.json")
    state_nomap = os.path.join(out, "state-nomap.json")
    for stale in (state_file, state_nomap):
        if os.path.exists(stale):
            os.remove(stale)                 # a state left from before would be restored

    def launch_args(map_file: str, state: str) -> List[str]:
        return [f"robots:=[{', '.join(robots)}]", f"lease_timeout:={args.lease_timeout}", "save_state:=true",
                f"state_file:={state}", f"map_file:={map_file}"]

    problems: List[str] = []
    errors: List[str] = []
    violations: List[str] = []

    def note(text: str) -> None:
        problems.append(text)
        print(f"station_manager: PROBLEM: {text}", flush=True)

    def progress(text: str) -> None:
        print(f"station_manager: {text}", flush=True)

    def on_signal(signum, _frame):
        raise KeyboardInterrupt(signal.Signals(signum).name)

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGHUP, on_signal)

    graph = Graph("room301 map", free_port(), launch_args(MAP_FILE, state_file),
                  os.path.join(out, "roslaunch.log"))
    os.environ["ROS_MASTER_URI"], os.environ["ROS_HOSTNAME"] = graph.master_uri, "127.0.0.1"
    progress(f"{len(robots)} robots ({robots[0]} ... {robots[-1]}), stations {stations}, "
             f"{args.requests} requests from {args.clients} clients, hold {args.hold} s, burst {args.burst}, "
             f"lease_timeout {args.lease_timeout} s, master on port {graph.port}, on {os.cpu_count()} cores")
    progress(" ".join(graph.cmd))
    progress(f"output in {out}")
    stop = threading.Event()
    phases: List[PhaseResult] = []
    probes: Dict[str, Optional[Dict]] = {}
    pid_start = pid_end = None
    end_checks: Dict[str, object] = {}
    rospy = None
    t_all = time.monotonic()
    with GraphRun(graph, stop, progress, note) as run:
        graph.bring_up(120.0)
        pid_start = graph.manager_pid()
        progress(f"manager up in {time.monotonic() - graph.started:.1f} s (pid {pid_start}), roslaunch pid "
                 f"{graph.proc.pid}, {len(graph.children)} processes under it")
        import rospy
        rospy.init_node("station_manager_bench", anonymous=True, disable_signals=True)

        def healthy() -> str:
            if graph.deaths:
                return f"the manager died: {graph.deaths[0]}"
            return "" if graph.alive() else "roslaunch ended"

        clients = Clients(robots, args.hold, args.lease_timeout, args.seed, stop, healthy)

        if args.probe:
            probes["map"] = run_probe(graph, args.probe, args.seed, note)
            if probes["map"]:
                progress(f"probe (1 client, sequential, persistent, map): reserve "
                         f"{fmt_ms(probes['map']['reserve_ms'])}; "
                         f"release {fmt_ms(probes['map']['release_ms'])}")

        def measured(run, *run_args) -> PhaseResult:
            pid = pid_start or 0
            before_m, before_c, before_o = read_proc(pid), os.times(), listen_overflows()
            res = run(*run_args)
            after_m, after_c, after_o = read_proc(pid), os.times(), listen_overflows()
            if before_o is not None and after_o is not None:
                res.listen_overflows = after_o - before_o
            if before_m and after_m:
                res.manager_cpu_s = after_m[1] - before_m[1]
                res.manager_threads = after_m[2]
            res.client_cpu_s = (after_c.user + after_c.system) - (before_c.user + before_c.system)
            phases.append(res)
            report(res)
            return res

        def report(res: PhaseResult) -> None:
            refused = ", ".join(f"{k} {v}" for k, v in sorted(res.refused.items())) or "none"
            progress(f"{res.name}: {res.requests} requests in {res.wall_s:.3f} s = "
                     f"{res.requests / res.wall_s:.1f} requests/s; granted {res.granted}, "
                     f"refused {sum(res.refused.values())} ({refused}), errors {len(res.errors)}")
            progress(f"  reserve {fmt_ms(res.reserve_ms)}")
            progress(f"  release {fmt_ms(res.release_ms)}")
            if res.first_call_ms and persistent_phase(res):
                progress(f"  first call of each thread (master lookup + connection + call) "
                         f"{fmt_ms(res.first_call_ms)}")
                progress(f"  reserve on the open connections (the threads' later calls) "
                         f"{fmt_ms(res.later_reserve_ms)}")
            slow = sum(1 for ms in res.reserve_ms if ms > 900.0)
            if slow or res.listen_overflows:
                progress(f"  {slow} reserve(s) took over 0.9 s; the kernel counted {res.listen_overflows} "
                         f"listen queue overflow(s) (TcpExt ListenOverflows, whole machine) meanwhile: a "
                         f"connect that finds the accept queue full is retried after 1 s (rospy's TCPROS "
                         f"server listens with a backlog of 5)")
            if res.manager_cpu_s is not None:
                progress(f"  CPU: manager {res.manager_cpu_s:.2f} s "
                         f"({100 * res.manager_cpu_s / res.wall_s:.0f} % of a core), this client "
                         f"{res.client_cpu_s:.2f} s; manager threads after it: {res.manager_threads}")
            for e in res.errors[:MAX_SHOWN]:
                progress(f"  error: {e}")
            for e in res.lapsed[:MAX_SHOWN]:
                progress(f"  lapsed (held longer than lease_timeout without a renew, not an error): {e}")

        measured(clients.pairs, f"pairs, persistent ({args.clients} clients)", args.requests,
                 args.clients, True, progress)
        if not args.no_nonpersistent:
            measured(clients.pairs, f"pairs, a connection per call ({args.clients} clients)", args.requests,
                     args.clients, False, progress)
        if args.burst:
            burst_proxies = [clients.proxies(True)[0] for _ in range(args.burst)]
            try:
                measured(clients.burst, f"burst of {args.burst}, new connections", args.burst, burst_proxies,
                         progress)
                measured(clients.burst, f"burst of {args.burst}, connected", args.burst, burst_proxies,
                         progress)
            finally:
                for p in burst_proxies:
                    p.close()
            time.sleep(1.0)
            st = read_proc(pid_start or 0)
            if st:
                progress(f"manager threads 1 s after the burst's connections closed: {st[2]}")

        # (a) never two holders at once
        grants = [g for res in phases for g in res.grants]
        found = overlaps(grants)
        violations += found
        progress(f"check (a) one holder per station, one station per robot: {len(grants)} holds, "
                 f"{len(found)} overlap(s)" + ("" if found else ": ok"))
        for v in found[:MAX_SHOWN]:
            progress(f"  VIOLATION: {v}")
        # (c) the state file (before anything else reads the manager)
        data, why = read_state_file(state_file)
        leases = None
        if data is None:
            violations.append(f"state file {state_file} unreadable: {why}")
        else:
            leases = data.get("leases")
            if leases:
                violations.append(f"state file lists {len(leases)} lease(s) after the run: {leases}")
        end_checks["state_file"] = data
        progress(f"check (c) state file {state_file}: " + (f"unreadable: {why}" if data is None else
                 json.dumps(data) + (": ok" if not leases else ": NOT EMPTY")))
        # (b) the reservations topic
        msg = latched_reservations(10.0)
        if msg is None:
            violations.append(f"no message on {TOPIC} in 10 s")
            progress(f"check (b) {TOPIC}: no message")
        else:
            held = {s.station: s.robot for s in msg.stations if s.robot}
            seen = {s.station for s in msg.stations}
            end_checks["reservations"] = {s.station: s.robot for s in msg.stations}
            progress(f"check (b) {TOPIC} (latched, read by a new subscriber): "
                     + ", ".join(f"{s.station}: {s.robot or 'free'}" for s in msg.stations)
                     + (": ok" if not held and seen == set(stations) else ""))
            if seen != set(stations):
                violations.append(f"{TOPIC} lists {sorted(seen)}, not the stations {stations}")
            for station, robot in sorted(held.items()):
                truth = ("the state file (saved under the manager's lock) has it free: the latched message "
                         "is older than the last change" if data is not None and not leases else "")
                violations.append(f"{TOPIC}: station '{station}' still held by {robot} after the run"
                                  + (f" ({truth})" if truth else ""))
        pid_end = graph.manager_pid()
    interrupted = run.interrupted

    # The manager's health over the run.
    if not interrupted:
        if graph.deaths and not any("the manager died" in text for text in problems):
            note(f"the manager died: {graph.deaths[0]}")
        if pid_start is not None and pid_end is not None and pid_end != pid_start:
            note(f"the manager's pid changed from {pid_start} to {pid_end} (it died and respawned)")
        elif pid_start is not None and pid_end is None and not problems:
            note("the manager did not answer getPid at the end")
    if graph.error_lines:
        note(f"{len(graph.error_lines)} [ERROR]/[FATAL]/Traceback line(s) in {graph.log_path}")
        for line in graph.error_lines[:MAX_SHOWN]:
            progress(f"  manager: {line}")
    progress(f"manager output: {graph.info_lines} INFO ({graph.refusal_lines} of them refusals: "
             f"NO_FREE_STATION, STATION_TAKEN), {graph.warn_lines} WARN, {len(graph.error_lines)} "
             f"ERROR lines; its log folder {graph.run_log_dir or '?'}")
    node_log_errors = scan_node_logs(graph.run_log_dir)
    for line in node_log_errors[:MAX_SHOWN]:
        progress(f"  node log: {line}")
    if node_log_errors:
        note(f"{len(node_log_errors)} ERROR/FATAL/Traceback line(s) in the node logs of {graph.run_log_dir}")

    # The path search's cost: the same probe on a manager without a map.
    if not interrupted and not problems and args.probe and not args.no_map_compare:
        nomap = Graph("no map", free_port(), launch_args("", state_nomap),
                      os.path.join(out, "roslaunch-nomap.log"))
        with GraphRun(nomap, stop, progress, note) as run:
            progress(f"no-map manager: {' '.join(nomap.cmd)}")
            nomap.bring_up(120.0)
            probes["nomap"] = run_probe(nomap, args.probe, args.seed, note)
            if probes["nomap"]:
                progress(f"probe (1 client, sequential, persistent, no map): reserve "
                         f"{fmt_ms(probes['nomap']['reserve_ms'])}; "
                         f"release {fmt_ms(probes['nomap']['release_ms'])}")
            if nomap.deaths:
                note(f"the no-map manager died: {nomap.deaths[0]}")
        interrupted = run.interrupted
    map_cost = None
    if probes.get("map") and probes.get("nomap"):
        a, b = percentile(probes["map"]["reserve_ms"], 50), percentile(probes["nomap"]["reserve_ms"], 50)
        if a is not None and b is not None:
            map_cost = a - b
            progress(f"path search on room301's map ({map_size(MAP_FILE)}): reserve p50 {a:.2f} ms with the "
                     f"map, {b:.2f} ms without: {map_cost:+.2f} ms a reserve (the search runs outside the "
                     f"manager's locks)")

    for res in phases:
        errors += res.errors
    if rospy is not None:
        rospy.signal_shutdown("bench done")

    elapsed = time.monotonic() - t_all
    main_res = phases[0] if phases else None
    figures = {}
    if main_res is not None:
        figures = {"granted": main_res.granted, "refused": sum(main_res.refused.values()),
                   "reserve_ms_p50": percentile(main_res.reserve_ms, 50),
                   "reserve_ms_p95": percentile(main_res.reserve_ms, 95),
                   "release_ms_p50": percentile(main_res.release_ms, 50),
                   "rps": main_res.requests / main_res.wall_s}
    bursts = [res for res in phases if res.name.startswith("burst")]
    results = {
        "command": graph.cmd, "out": out, "state_file": state_file, "elapsed_s": round(elapsed, 1),
        "args": vars(args), "robots": robots, "stations": stations,
        "phases": [{"name": res.name, "requests": res.requests, "wall_s": res.wall_s,
                    "requests_per_s": res.requests / res.wall_s, "granted": res.granted,
                    "refused": dict(res.refused), "errors": res.errors, "lapsed": res.lapsed,
                    "reserve_ms": summary(res.reserve_ms), "release_ms": summary(res.release_ms),
                    "first_call_ms": summary(res.first_call_ms),
                    "later_reserve_ms": summary(res.later_reserve_ms), "holds": len(res.grants),
                    "manager_cpu_s": res.manager_cpu_s, "client_cpu_s": res.client_cpu_s,
                    "manager_threads": res.manager_threads, "listen_overflows": res.listen_overflows}
                   for res in phases],
        "probes": {k: (dict(v, reserve=summary(v["reserve_ms"]), release=summary(v["release_ms"]))
                       if v else None)
                   for k, v in probes.items()},
        "map_cost_ms": map_cost, "end_checks": end_checks, "errors": errors, "violations": violations,
        "problems": problems, "manager_pid": [pid_start, pid_end], "manager_error_lines": graph.error_lines,
        "interrupted": interrupted}
    with open(os.path.join(out, "results.json"), "w") as f:
        json.dump(results, f, indent=1, default=str)

    print()
    lapsed = sum(len(res.lapsed) for res in phases)
    progress(f"{len(errors)} error(s), {len(violations)} violation(s), {len(problems)} problem(s), "
             f"{lapsed} lapsed lease(s) in {elapsed:.1f} s; "
             f"latencies client side, ms, persistent ServiceProxy per thread unless said; {out}/results.json")
    for text in violations[:MAX_SHOWN]:
        progress(f"VIOLATION: {text}")
    if errors or violations or problems or interrupted:
        progress("NOT A CLEAN RUN")
    line = (f"RESULT station_manager requests={args.requests} clients={args.clients} "
            f"granted={figures.get('granted', 0)} refused={figures.get('refused', 0)} errors={len(errors)} "
            f"violations={len(violations)} reserve_ms_p50={fmt(figures.get('reserve_ms_p50'))} "
            f"reserve_ms_p95={fmt(figures.get('reserve_ms_p95'))} "
            f"release_ms_p50={fmt(figures.get('release_ms_p50'))} "
            f"rps={fmt(figures.get('rps'), 1)}")
    if bursts:
        line += f" burst={args.burst}"
    for res, tag in zip(bursts, ("burst", "burst_warm")):
        line += (f" {tag}_reserve_ms_p95={fmt(percentile(res.reserve_ms, 95))} "
                 f"{tag}_reserve_ms_max={fmt(max(res.reserve_ms) if res.reserve_ms else None)}")
    if map_cost is not None:
        line += f" map_cost_ms={map_cost:.2f}"
    print(line, flush=True)
    if interrupted:
        return 130
    return 1 if errors or violations or problems else 0


class GraphRun:
    """``with GraphRun(graph, ...) as run:`` around a graph's use (bring_up in the block): at the
    end, also on RuntimeError (noted) and Ctrl-C, SIGTERM or SIGHUP (``run.interrupted``), sets
    ``stop``, stops the graph shielded from signals and says what had to be killed."""

    def __init__(self, graph: Graph, stop: threading.Event, progress, note):
        self.graph, self.stop, self.progress, self.note = graph, stop, progress, note
        self.interrupted = False

    def __enter__(self) -> "GraphRun":
        return self

    def __exit__(self, kind, error, _tb) -> bool:
        self.stop.set()
        if kind is not None and issubclass(kind, KeyboardInterrupt):
            self.interrupted = True
            print(f"\nstation_manager: interrupted ({str(error) or 'SIGINT'}): stopping", flush=True)
        elif kind is not None and issubclass(kind, RuntimeError):
            self.note(str(error))
        restore = shield()
        killed = self.graph.stop()
        restore()
        if killed:
            self.progress(f"had to kill: {', '.join(killed)}")
        return kind is not None and issubclass(kind, (KeyboardInterrupt, RuntimeError))


def persistent_phase(res: PhaseResult) -> bool:
    return "persistent" in res.name


def shield():
    """Until the returned function is called, Ctrl-C (and SIGTERM, SIGHUP) do not cut the clean-up
    short: they are said and ignored."""
    def later(signum, _frame):
        print(f"station_manager: {signal.Signals(signum).name}: stopping the ROS graph first", flush=True)
    before = {sig: signal.signal(sig, later) for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}

    def restore() -> None:
        for sig, handler in before.items():
            signal.signal(sig, handler)
    return restore


def scan_node_logs(run_log_dir: Optional[str]) -> List[str]:
    """ERROR/FATAL lines and tracebacks in the run's station_manager log files."""
    found: List[str] = []
    if not run_log_dir or not os.path.isdir(run_log_dir):
        return found
    for name in sorted(os.listdir(run_log_dir)):
        if not name.startswith("station_manager"):
            continue
        try:
            with open(os.path.join(run_log_dir, name), errors="replace") as f:
                for line in f:
                    if re.search(r"\b(ERROR|FATAL)\b|Traceback", line):
                        found.append(f"{name}: {line.rstrip()}")
        except OSError:
            continue
    return found


if __name__ == "__main__":
    sys.exit(main())
