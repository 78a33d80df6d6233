"""The soak benchmark's bookkeeping (bench/soak): per-process memory and file-descriptor samples,
node deaths, growth from the warm-up sample to the end, the cycle results, the table, the RESULT
line and the plot. Pure: no rospy; /proc is read through a root directory that tests replace.

Units: RSS in kB as /proc/<pid>/status reports it (KiB), growth in MB = MiB (kB / 1024); times in
s of wall time since the run started; a sample's ``cycle`` is the number of cycles the test loop
had finished when it was taken (0: before the first).

Names: a graph node is its ROS name (``/leela_simulator``); processes that are not nodes
(``rosmaster``, ``roslaunch``) have names without the leading slash, are sampled and tabled the
same way, but stay out of the RESULT line's maxima (see ``summarize``).
"""
from __future__ import annotations

import json
import math
import os
import re
from dataclasses import asdict, dataclass, field
from typing import Dict, Iterable, List, Optional, Sequence, Tuple

KB_PER_MB = 1024.0


# --- /proc -------------------------------------------------------------------------------------

def parse_status(text: str) -> Dict[str, int]:
    """The numeric fields of /proc/<pid>/status: ``{"VmRSS": kB, "Threads": n, ...}``."""
    out: Dict[str, int] = {}
    for line in text.splitlines():
        key, sep, value = line.partition(":")
        parts = value.split()
        if sep and parts and re.fullmatch(r"-?\d+", parts[0]):
            out[key.strip()] = int(parts[0])
    return out


def parse_starttime(stat_text: str) -> int:
    """Field 22 of /proc/<pid>/stat (start time in clock ticks after boot): with the pid, it
    identifies a process even when the pid is reused. The command name (field 2) is in
    parentheses and may hold spaces and parentheses itself, so fields are counted after the last
    ')'."""
    rest = stat_text[stat_text.rindex(")") + 2:].split()
    return int(rest[19])      # rest[0] is field 3 (state)


def fd_kind(link: str) -> str:
    """What an /proc/<pid>/fd/N link points to: socket, pipe, anon (eventfd, epoll, timerfd...),
    dev (a device file) or file."""
    for prefix, kind in (("socket:", "socket"), ("pipe:", "pipe"), ("anon_inode:", "anon"), ("/dev/", "dev")):
        if link.startswith(prefix):
            return kind
    return "file"


@dataclass
class ProcStats:
    """One process at one moment."""
    pid: int
    starttime: int
    rss_kb: int
    threads: int
    fds: int
    fd_kinds: Dict[str, int] = field(default_factory=dict)


def read_proc(pid: int, root: str = "/proc") -> Optional[ProcStats]:
    """RSS, threads and open file descriptors of ``pid``; None when the process is gone (or is a
    zombie, which has no VmRSS)."""
    base = os.path.join(root, str(pid))
    try:
        with open(os.path.join(base, "stat")) as f:
            starttime = parse_starttime(f.read())
        with open(os.path.join(base, "status")) as f:
            status = parse_status(f.read())
        names = os.listdir(os.path.join(base, "fd"))
    except (OSError, ValueError, IndexError):
        return None
    if "VmRSS" not in status:
        return None
    kinds: Dict[str, int] = {}
    for name in names:
        try:
            kind = fd_kind(os.readlink(os.path.join(base, "fd", name)))
        except OSError:           # closed between listdir and readlink
            continue
        kinds[kind] = kinds.get(kind, 0) + 1
    return ProcStats(pid, starttime, status["VmRSS"], status.get("Threads", 0), sum(kinds.values()), kinds)


# --- samples and deaths ------------------------------------------------------------------------

@dataclass
class Sample:
    cycle: int            # cycles finished when taken
    t: float              # s (wall) since the run started
    pid: int
    rss_kb: int
    fds: int
    threads: int


@dataclass
class NodeHistory:
    """Every sample of one node (or process) and how often it died while the run was on."""
    name: str
    samples: List[Sample] = field(default_factory=list)
    pids: List[int] = field(default_factory=list)            # each pid it ran with, in order
    deaths_seen: int = 0       # alive at one sample, then gone or another process at a later one
    deaths_reported: int = 0   # roslaunch's "process has died / finished / restarting" lines
    alive: bool = False        # at the latest sample
    fd_kinds_first: Dict[str, int] = field(default_factory=dict)
    fd_kinds_last: Dict[str, int] = field(default_factory=dict)

    @property
    def deaths(self) -> int:
        """Deaths and respawns: roslaunch's reports and the samples may each miss some (two
        respawns between samples; a node that dies before it registers), so the larger count."""
        return max(self.deaths_seen, self.deaths_reported)


class GraphTracker:
    """Collects samples by node name and counts deaths: a node that was alive at one sample and
    is gone, unreachable or a different process (pid, start time) at a later one died once, however
    long it stays away; a respawn is a death too. Deaths are counted only while ``live`` is true:
    the bench clears it when the test loop has finished, as the launch then stops every node."""

    def __init__(self):
        self.nodes: Dict[str, NodeHistory] = {}
        self.identity: Dict[str, Tuple[int, int]] = {}   # name -> (pid, starttime) last seen alive
        self.live = True

    def history(self, name: str) -> NodeHistory:
        if name not in self.nodes:
            self.nodes[name] = NodeHistory(name)
        return self.nodes[name]

    def observe(self, name: str, stats: Optional[ProcStats], cycle: int, t: float) -> None:
        """One node at one sample: its /proc stats, or None when it is gone or unreachable."""
        h = self.history(name)
        if stats is None:
            if h.alive and self.live:
                h.deaths_seen += 1
            h.alive = False
            return
        ident = (stats.pid, stats.starttime)
        if self.identity.get(name) not in (None, ident) and h.alive and self.live:
            h.deaths_seen += 1                    # replaced between two samples (respawned)
        self.identity[name] = ident
        if not h.pids or h.pids[-1] != stats.pid:
            h.pids.append(stats.pid)
        h.alive = True
        if not h.samples:
            h.fd_kinds_first = dict(stats.fd_kinds)
        h.fd_kinds_last = dict(stats.fd_kinds)
        h.samples.append(Sample(cycle, round(t, 2), stats.pid, stats.rss_kb, stats.fds, stats.threads))

    def missing(self, names_now: Iterable[str], cycle: int, t: float) -> None:
        """Nodes seen before that the master no longer lists."""
        now = set(names_now)
        for name, h in self.nodes.items():
            if name not in now and h.alive and name.startswith("/"):
                self.observe(name, None, cycle, t)

    def reported_death(self, name: str) -> None:
        if self.live:
            self.history(name).deaths_reported += 1

    @property
    def deaths(self) -> int:
        return sum(h.deaths for h in self.nodes.values())


# --- roslaunch and test-loop output ------------------------------------------------------------

_ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")


def strip_ansi(line: str) -> str:
    return _ANSI.sub("", line)


@dataclass
class CycleLine:
    """leela_docking_testing's line at the end of each cycle (``cycle 3/10: dock=SUCCESS(0) ...``)."""
    n: int
    total: Optional[int]          # None for an endless loop ("inf")
    ok: bool                      # docked and undocked, as far as the line tells


def parse_cycle_line(line: str) -> Optional[CycleLine]:
    """The live view of a cycle; the results file is the authority (``cycle_succeeded``). A cycle
    is ok when the line reports dock and undock SUCCESS and no failure text in brackets after
    them, which also holds when later versions add fields (a charge step) between them."""
    m = re.match(r"^cycle (\d+)/(\d+|inf): (.*)$", strip_ansi(line).strip())
    if not m:
        return None
    body = m.group(3)
    ok = bool(re.search(r"(^|\s)dock=SUCCESS\b", body) and re.search(r"(^|\s)undock=SUCCESS\b", body)
              and not re.search(r"\s\[.*\]$", body))
    return CycleLine(int(m.group(1)), None if m.group(2) == "inf" else int(m.group(2)), ok)


def is_result_line(line: str) -> bool:
    return strip_ansi(line).startswith("RESULT ")


@dataclass
class ProcessEvent:
    """A line of roslaunch's process monitor about one of its processes."""
    kind: str                    # "died", "finished", "restarting" or "required"
    process: str                 # roslaunch's process name, e.g. "leela_docking_core-5"
    node: str                    # the node's name, e.g. "/leela_docking_core"
    exit_code: Optional[int] = None


def node_of_process(process: str) -> str:
    """roslaunch names a node's process after the node and a counter: ``ns/name-3`` -> ``/ns/name``."""
    return "/" + re.sub(r"-\d+$", "", process).lstrip("/")


def parse_roslaunch_event(line: str) -> Optional[ProcessEvent]:
    line = strip_ansi(line)
    m = re.search(r"REQUIRED process \[([^\]]+)\] has died", line)
    if m:
        return ProcessEvent("required", m.group(1), node_of_process(m.group(1)))
    m = re.match(r"^\[([^\]\s]+)\] (process has died|process has finished cleanly|restarting process)(.*)$",
                 line.strip())
    if not m:
        return None
    kind = {"process has died": "died", "process has finished cleanly": "finished",
            "restarting process": "restarting"}[m.group(2)]
    code = re.search(r"exit code (-?\d+)", m.group(3))
    return ProcessEvent(kind, m.group(1), node_of_process(m.group(1)), int(code.group(1)) if code else None)


def cycle_succeeded(record: dict) -> bool:
    """A cycle of the results file docked and undocked. An explicit ``success`` field (a later
    test loop may judge the charge step too) wins; otherwise docked, undock SUCCESS (0) and no
    failure text."""
    if "success" in record:
        return bool(record["success"])
    return bool(record.get("docked")) and record.get("undock_result") == 0 and not record.get("failure")


# --- growth ------------------------------------------------------------------------------------

def slope(xs: Sequence[float], ys: Sequence[float]) -> float:
    """Least-squares slope of ys over xs (nan with fewer than two distinct xs)."""
    n = len(xs)
    if n < 2:
        return math.nan
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    if sxx == 0:
        return math.nan
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx


@dataclass
class Growth:
    """One node from its warm-up sample to its last sample."""
    name: str
    start: Sample                 # first sample
    warmup: Sample                # first sample at or after the warm-up cycle (baseline)
    end: Sample                   # last sample
    deaths: int
    pids: int                     # how many processes it ran as

    @property
    def rss_growth_mb(self) -> float:
        return (self.end.rss_kb - self.warmup.rss_kb) / KB_PER_MB

    @property
    def fd_growth(self) -> int:
        return self.end.fds - self.warmup.fds

    @property
    def threads_growth(self) -> int:
        return self.end.threads - self.warmup.threads


def end_cycle_of(cycles: int) -> int:
    """The last cycle whose sample counts for growth: N - 1. The test loop prints its last
    cycle's line and exits at once, so the sample after cycle N races its shutdown (its own and its
    peers' connections closing); the sample after cycle N - 1 is the last one taken in the same
    state as all the others, between two cycles. (N for a run of one cycle.)"""
    return cycles - 1 if cycles >= 2 else cycles


def default_warmup(cycles: int) -> int:
    """Cycles before the baseline sample: a third of the run, 1 to 10, and before the end sample
    (``end_cycle_of``). Imports, caches, the allocator's arenas and the first connections settle
    in the first cycles; and about a minute (wall) after the start every rospy node of the
    simulation closes one or two sockets with their threads once, which a baseline before it
    would count as a negative growth hiding a real one (10 cycles at 4x real time: ~100 s)."""
    return max(0, min(10, max(1, cycles // 3), cycles - 1))


def _window(h: NodeHistory, warmup_cycle: int, end_cycle: Optional[int]) -> List[Sample]:
    return [s for s in h.samples if s.cycle >= warmup_cycle and (end_cycle is None or s.cycle <= end_cycle)]


def growth_of(h: NodeHistory, warmup_cycle: int, end_cycle: Optional[int] = None) -> Optional[Growth]:
    """From the first sample at or after the warm-up cycle to the last at or before ``end_cycle``
    (None: the last sample); None when the node has no sample in between (it died or appeared too
    late to measure)."""
    window = _window(h, warmup_cycle, end_cycle)
    if not window:
        return None
    return Growth(h.name, h.samples[0], window[0], window[-1], h.deaths, len(h.pids))


def rss_slope_mb_per_1000(h: NodeHistory, warmup_cycle: int, end_cycle: Optional[int] = None) -> float:
    """RSS trend between the warm-up and the end, MB per 1000 cycles, a least-squares line through
    every sample (less sensitive to one noisy sample than end minus warm-up)."""
    window = _window(h, warmup_cycle, end_cycle)
    return 1000.0 * slope([s.cycle for s in window], [s.rss_kb / KB_PER_MB for s in window])


def is_graph_node(name: str) -> bool:
    return name.startswith("/")


@dataclass
class SoakSummary:
    cycles_requested: int
    cycles_run: int               # cycles the test loop reported
    succeeded: int                # docked and undocked
    node_deaths: int
    warmup_cycle: int
    end_cycle: int                # growth ends at the last sample at or before it (end_cycle_of)
    growth: List[Growth]          # every node and process with a baseline, largest RSS growth first
    unmeasured: List[str]         # nodes without a baseline sample
    rss_growth_mb: float          # largest of the graph's nodes
    rss_node: str
    fd_growth: int                # largest of the graph's nodes
    fd_node: str

    @property
    def failures(self) -> int:
        """Requested cycles that did not dock and undock (those never run included), plus node
        deaths."""
        return self.cycles_requested - self.succeeded + self.node_deaths


def summarize(tracker: GraphTracker, cycles_requested: int, cycles_run: int, succeeded: int,
              warmup_cycle: int, end_cycle: Optional[int] = None) -> SoakSummary:
    """The RESULT figures: the LARGEST growth of any one graph node (max over nodes, not the sum),
    each node from its first sample at or after ``warmup_cycle`` to its last at or before
    ``end_cycle`` (default ``end_cycle_of(cycles_requested)``); rosmaster and roslaunch are tabled
    but are not nodes of the graph."""
    end_cycle = end_cycle_of(cycles_requested) if end_cycle is None else end_cycle
    growth, unmeasured = [], []
    for name in sorted(tracker.nodes):
        g = growth_of(tracker.nodes[name], warmup_cycle, end_cycle)
        if g is None:
            unmeasured.append(name)
        else:
            growth.append(g)
    growth.sort(key=lambda g: (-g.rss_growth_mb, g.name))
    nodes = [g for g in growth if is_graph_node(g.name)]
    top_rss = max(nodes, key=lambda g: g.rss_growth_mb, default=None)
    top_fd = max(nodes, key=lambda g: g.fd_growth, default=None)
    return SoakSummary(cycles_requested, cycles_run, succeeded, tracker.deaths, warmup_cycle, end_cycle,
                       growth, unmeasured,
                       top_rss.rss_growth_mb if top_rss else math.nan, top_rss.name if top_rss else "-",
                       top_fd.fd_growth if top_fd else 0, top_fd.name if top_fd else "-")


def result_line(s: SoakSummary) -> str:
    rss = "nan" if math.isnan(s.rss_growth_mb) else f"{s.rss_growth_mb:.1f}"
    return (f"RESULT cycles={s.succeeded}/{s.cycles_requested} failures={s.failures} "
            f"rss_growth_mb={rss} fd_growth={s.fd_growth}")


def format_table(s: SoakSummary, tracker: GraphTracker) -> str:
    """One row per node: RSS at the start, at the warm-up and at the end (MB), growth, the trend
    after the warm-up (MB per 1000 cycles), fds and threads at the warm-up and end, deaths."""
    rows = [f"{'node':30s} {'rss MB start':>12s} {'warm-up':>8s} {'end':>8s} {'growth':>8s} {'MB/1000c':>9s} "
            f"{'fds':>9s} {'threads':>9s} {'deaths':>6s} {'cycles':>9s}"]
    for g in s.growth:
        trend = rss_slope_mb_per_1000(tracker.nodes[g.name], s.warmup_cycle, s.end_cycle)
        rows.append(
            f"{g.name:30s} {g.start.rss_kb / KB_PER_MB:12.1f} {g.warmup.rss_kb / KB_PER_MB:8.1f} "
            f"{g.end.rss_kb / KB_PER_MB:8.1f} {g.rss_growth_mb:+8.2f} "
            f"{'-' if math.isnan(trend) else format(trend, '+.1f'):>9s} "
            f"{f'{g.warmup.fds}->{g.end.fds}':>9s} {f'{g.warmup.threads}->{g.end.threads}':>9s} "
            f"{g.deaths:6d} {f'{g.warmup.cycle}-{g.end.cycle}':>9s}")
    for name in s.unmeasured:
        h = tracker.nodes[name]
        rows.append(f"{name:30s} no sample after the warm-up ({len(h.samples)} samples, deaths {h.deaths})")
    return "\n".join(rows)


# --- progress ----------------------------------------------------------------------------------

def format_duration(seconds: float) -> str:
    if seconds is None or math.isnan(seconds) or math.isinf(seconds):
        return "?"
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}h{m:02d}m" if h else f"{m}m{s:02d}s" if m else f"{s}s"


def progress_line(done: int, total: int, ok: int, elapsed: float, since_first: Optional[Tuple[int, float]] = None,
                  worst: Optional[Tuple[str, float, int]] = None) -> str:
    """``soak: cycle 12/1000 ok 12 failed 0 | 2m05s, 10.4 s/cycle, ETA 2h53m | max rss +1.2 MB ...``.
    ``since_first`` (cycle, elapsed s) of an earlier cycle gives the pace without the start-up;
    ``worst``: (node, rss growth MB, largest fd growth) since the warm-up."""
    if since_first and done > since_first[0]:
        pace = (elapsed - since_first[1]) / (done - since_first[0])
    else:
        pace = elapsed / done if done else math.nan
    line = (f"soak: cycle {done}/{total} ok {ok} failed {done - ok} | {format_duration(elapsed)}, "
            f"{pace:.1f} s/cycle, ETA {format_duration(pace * (total - done))}")
    if worst:
        line += f" | max rss {worst[1]:+.1f} MB ({worst[0]}), max fds {worst[2]:+d}"
    return line


def running_worst(tracker: GraphTracker, warmup_cycle: int,
                  end_cycle: Optional[int] = None) -> Optional[Tuple[str, float, int]]:
    """(node, growth MB) of the graph node that grew most so far, and the largest fd growth."""
    best: Optional[Tuple[str, float]] = None
    fds = None
    for h in tracker.nodes.values():
        g = growth_of(h, warmup_cycle, end_cycle) if is_graph_node(h.name) else None
        if g is None:
            continue
        if best is None or g.rss_growth_mb > best[1]:
            best = (g.name, g.rss_growth_mb)
        fds = g.fd_growth if fds is None else max(fds, g.fd_growth)
    return None if best is None else (best[0], best[1], fds or 0)


# --- results file and plot ---------------------------------------------------------------------

def results_json(s: SoakSummary, tracker: GraphTracker, meta: dict) -> dict:
    """Everything the run measured: the summary, per node its growth and every sample as
    [cycle, t, pid, rss_kb, fds, threads]."""
    def nan_none(v):
        return None if isinstance(v, float) and math.isnan(v) else v
    growth = {g.name: g for g in s.growth}
    nodes = {}
    for name, h in sorted(tracker.nodes.items()):
        g = growth.get(name)
        nodes[name] = {
            "graph_node": is_graph_node(name),
            "pids": h.pids,
            "deaths": h.deaths, "deaths_seen": h.deaths_seen, "deaths_reported": h.deaths_reported,
            "rss_growth_mb": round(g.rss_growth_mb, 3) if g else None,
            "fd_growth": g.fd_growth if g else None,
            "threads_growth": g.threads_growth if g else None,
            "rss_mb_per_1000_cycles": nan_none(round(rss_slope_mb_per_1000(h, s.warmup_cycle, s.end_cycle), 3)),
            "warmup": asdict(g.warmup) if g else None,
            "end": asdict(g.end) if g else None,
            "fd_kinds_first": h.fd_kinds_first, "fd_kinds_last": h.fd_kinds_last,
            "samples": [[x.cycle, x.t, x.pid, x.rss_kb, x.fds, x.threads] for x in h.samples],
        }
    return {
        "result": result_line(s),
        "cycles_requested": s.cycles_requested, "cycles_run": s.cycles_run, "succeeded": s.succeeded,
        "failures": s.failures, "node_deaths": s.node_deaths, "warmup_cycle": s.warmup_cycle,
        "end_cycle": s.end_cycle,
        "rss_growth_mb": nan_none(round(s.rss_growth_mb, 3)), "rss_growth_node": s.rss_node,
        "fd_growth": s.fd_growth, "fd_growth_node": s.fd_node,
        "unmeasured": s.unmeasured, "meta": meta, "nodes": nodes,
    }


def write_json(path: str, data: dict) -> None:
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(data, f, indent=1)
    os.replace(tmp, path)


def plot_soak(tracker: GraphTracker, warmup_cycle: int, end_cycle: int, path: str, title: str = "") -> None:
    """RSS per node over the cycles (MB), its change from the node's warm-up sample, and the open
    file descriptors; the warm-up and end samples' cycles dashed (rosmaster and roslaunch
    dotted). Writes a PNG."""
    from .report import _pyplot
    plt = _pyplot()
    fig, (ax_rss, ax_growth, ax_fd) = plt.subplots(3, 1, figsize=(10, 9.5), sharex=True,
                                                   gridspec_kw={"height_ratios": [3, 3, 2]})
    cmap = plt.get_cmap("tab20")
    for i, name in enumerate(sorted(tracker.nodes)):
        h = tracker.nodes[name]
        if not h.samples:
            continue
        style = {"color": cmap(i % 20), "lw": 1.2, "ls": "-" if is_graph_node(name) else ":"}
        xs = [s.cycle for s in h.samples]
        ax_rss.plot(xs, [s.rss_kb / KB_PER_MB for s in h.samples], label=name, **style)
        g = growth_of(h, warmup_cycle)
        if g is not None:
            ax_growth.plot(xs, [(s.rss_kb - g.warmup.rss_kb) / KB_PER_MB for s in h.samples], **style)
        ax_fd.plot(xs, [s.fds for s in h.samples], **style)
    for ax in (ax_rss, ax_growth, ax_fd):
        for x in sorted({warmup_cycle, end_cycle}):
            ax.axvline(x, color="0.4", ls="--", lw=0.8)
    ax_rss.set_ylabel("RSS [MB]")
    ax_growth.set_ylabel("RSS - warm-up [MB]")
    ax_fd.set_ylabel("open fds")
    ax_fd.set_xlabel("cycles finished (dashed: the warm-up and end samples)")
    ax_rss.set_title(title or "Soak: memory and file descriptors per node")
    ax_rss.legend(fontsize=7, ncol=3, loc="best")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
