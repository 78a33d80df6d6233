"""bench/soak's bookkeeping (leela_docking.analysis.soak): /proc parsing, death counting, growth
windows, the roslaunch and test-loop lines, the RESULT line."""
import json
import math
import os

import pytest

from leela_docking.analysis import soak

STATUS = """Name:\tpython3
Umask:\t0022
State:\tS (sleeping)
Pid:\t4242
VmPeak:\t  612345 kB
VmRSS:\t   56300 kB
RssAnon:\t   40000 kB
Threads:\t14
voluntary_ctxt_switches:\t1234
"""


def stat_line(pid, comm, starttime):
    # fields 3.. after "pid (comm) ": state ppid pgrp session tty tpgid flags minflt cminflt majflt
    # cmajflt utime stime cutime cstime priority nice num_threads itrealvalue starttime ...
    rest = ["S"] + ["1"] * 18 + [str(starttime)] + ["0"] * 10
    return f"{pid} ({comm}) " + " ".join(rest) + "\n"


def fake_proc(root, pid, rss_kb=1000, threads=3, starttime=777, fds=("socket:[1]", "pipe:[2]", "/dev/null"),
              comm="python3"):
    base = root / str(pid)
    (base / "fd").mkdir(parents=True)
    (base / "stat").write_text(stat_line(pid, comm, starttime))
    (base / "status").write_text(STATUS.replace("56300", str(rss_kb)).replace("Threads:\t14", f"Threads:\t{threads}"))
    for i, target in enumerate(fds):
        os.symlink(target, str(base / "fd" / str(i)))
    return base


def stats(pid=10, rss_kb=1000, fds=20, threads=5, starttime=1):
    return soak.ProcStats(pid, starttime, rss_kb, threads, fds, {"socket": fds})


def test_status_fields_and_start_time():
    st = soak.parse_status(STATUS)
    assert st["VmRSS"] == 56300 and st["Threads"] == 14 and st["Pid"] == 4242 and "State" not in st
    # The command name may hold spaces and parentheses: fields are counted after the last ')'.
    assert soak.parse_starttime(stat_line(42, "a (b) c", 123456)) == 123456


def test_fd_kinds():
    kinds = [soak.fd_kind(x) for x in ("socket:[123]", "pipe:[9]", "anon_inode:[eventpoll]", "/dev/pts/0",
                                       "/work/x.log")]
    assert kinds == ["socket", "pipe", "anon", "dev", "file"]


def test_read_proc_from_a_proc_tree(tmp_path):
    fake_proc(tmp_path, 4242, rss_kb=56300, threads=14, starttime=99)
    st = soak.read_proc(4242, root=str(tmp_path))
    assert (st.pid, st.starttime, st.rss_kb, st.threads, st.fds) == (4242, 99, 56300, 14, 3)
    assert st.fd_kinds == {"socket": 1, "pipe": 1, "dev": 1}
    assert soak.read_proc(4243, root=str(tmp_path)) is None            # gone
    zombie = fake_proc(tmp_path, 5000)
    (zombie / "status").write_text("Name:\tx\nState:\tZ (zombie)\nThreads:\t1\n")
    assert soak.read_proc(5000, root=str(tmp_path)) is None            # no memory to measure


def test_read_proc_of_this_process():
    st = soak.read_proc(os.getpid())
    if st is None:
        pytest.skip("no /proc here")
    assert st.rss_kb > 1000 and st.fds >= 3 and st.threads >= 1


def test_a_node_that_goes_away_died_once():
    t = soak.GraphTracker()
    t.observe("/a", stats(), 0, 0.0)
    t.observe("/a", None, 1, 10.0)
    t.observe("/a", None, 2, 20.0)          # still gone: the same death
    assert t.nodes["/a"].deaths == 1 and t.deaths == 1
    assert len(t.nodes["/a"].samples) == 1


def test_a_respawn_is_a_death_even_between_two_samples():
    t = soak.GraphTracker()
    t.observe("/mux", stats(pid=10), 0, 0.0)
    t.observe("/mux", stats(pid=10), 1, 10.0)
    t.observe("/mux", stats(pid=11), 2, 20.0)              # another process
    t.observe("/mux", stats(pid=11, starttime=5), 3, 30.0)  # same pid reused, another process
    h = t.nodes["/mux"]
    assert h.deaths_seen == 2 and h.pids == [10, 11]
    # roslaunch said it twice as well: the larger count, not the sum.
    t.reported_death("/mux")
    t.reported_death("/mux")
    assert h.deaths == 2
    t.reported_death("/mux")
    assert h.deaths == 3


def test_nodes_the_master_no_longer_lists_died_and_shutdown_is_not_a_death():
    t = soak.GraphTracker()
    for name in ("/a", "/b", "rosmaster"):
        t.observe(name, stats(), 0, 0.0)
    t.missing(["/a", "rosmaster"], 1, 10.0)
    assert t.nodes["/b"].deaths == 1 and t.nodes["/a"].deaths == 0
    t.live = False                     # the test loop has finished: the launch stops the nodes
    t.observe("/a", None, 2, 20.0)
    t.reported_death("/a")
    assert t.deaths == 1


def history(name, rss_by_cycle, fds_by_cycle=None):
    t = soak.GraphTracker()
    for cycle, rss in rss_by_cycle.items():
        fds = (fds_by_cycle or {}).get(cycle, 20)
        t.observe(name, stats(rss_kb=rss, fds=fds), cycle, 10.0 * cycle)
    return t


def test_growth_from_the_warm_up_to_the_end_sample():
    t = history("/sim", {0: 50000, 1: 51000, 2: 52024, 3: 52024, 4: 53048, 5: 40000},
                {0: 30, 1: 30, 2: 31, 3: 33, 4: 34, 5: 10})
    g = soak.growth_of(t.nodes["/sim"], warmup_cycle=2, end_cycle=4)
    assert g.warmup.cycle == 2 and g.end.cycle == 4 and g.start.cycle == 0
    assert g.rss_growth_mb == pytest.approx(1.0) and g.fd_growth == 3
    assert soak.growth_of(t.nodes["/sim"], 2).end.cycle == 5          # no end: the last sample
    assert soak.growth_of(t.nodes["/sim"], 6) is None                 # nothing after the warm-up
    # A steady 1 MB per cycle is 1000 MB per 1000 cycles.
    steady = history("/x", {c: 10000 + 1024 * c for c in range(2, 9)})
    assert soak.rss_slope_mb_per_1000(steady.nodes["/x"], 2) == pytest.approx(1000.0)
    assert math.isnan(soak.slope([1.0], [2.0])) and math.isnan(soak.slope([1.0, 1.0], [2.0, 3.0]))


def test_warm_up_and_end_cycles():
    assert [soak.default_warmup(n) for n in (1, 2, 5, 12, 30, 200, 1000)] == [0, 1, 1, 4, 10, 10, 10]
    assert [soak.end_cycle_of(n) for n in (1, 2, 5, 1000)] == [1, 1, 4, 999]
    for n in range(2, 50):
        assert soak.default_warmup(n) < soak.end_cycle_of(n) or n == 2


def tracker_of_a_run():
    t = soak.GraphTracker()
    rss = {"/leela_simulator": (55000, 1024), "/leela_docking_testing": (49000, 3072),
           "/mux_cmdvel": (11000, 0), "rosmaster": (34000, 10240)}
    fds = {"/leela_simulator": 1, "/leela_docking_testing": 0, "/mux_cmdvel": 0, "rosmaster": 50}
    for cycle in range(0, 6):
        for name, (base, per) in rss.items():
            t.observe(name, stats(rss_kb=base + per * cycle, fds=20 + fds[name] * cycle), cycle, 10.0 * cycle)
    return t


def test_summary_takes_the_largest_graph_node_not_the_master():
    t = tracker_of_a_run()
    s = soak.summarize(t, cycles_requested=5, cycles_run=5, succeeded=4, warmup_cycle=1)
    assert s.end_cycle == 4 and s.unmeasured == []
    # testing: 3 MB per cycle over cycles 1..4; rosmaster grows more but is not a node.
    assert (s.rss_node, s.rss_growth_mb) == ("/leela_docking_testing", pytest.approx(9.0))
    assert (s.fd_node, s.fd_growth) == ("/leela_simulator", 3)
    assert [g.name for g in s.growth][0] == "rosmaster"               # tabled, largest first
    assert s.failures == 1
    assert soak.result_line(s) == "RESULT cycles=4/5 failures=1 rss_growth_mb=9.0 fd_growth=3"
    table = soak.format_table(s, t)
    assert "/leela_docking_testing" in table and "+9.00" in table and "21->24" in table


def test_failures_count_cycles_never_run_and_node_deaths():
    t = tracker_of_a_run()
    t.observe("/mux_cmdvel", None, 6, 60.0)
    s = soak.summarize(t, cycles_requested=10, cycles_run=6, succeeded=6, warmup_cycle=1)
    assert s.node_deaths == 1 and s.failures == 10 - 6 + 1
    assert soak.result_line(s).startswith("RESULT cycles=6/10 failures=5 ")


def test_a_run_without_samples_says_nan():
    s = soak.summarize(soak.GraphTracker(), 5, 0, 0, 1)
    assert soak.result_line(s) == "RESULT cycles=0/5 failures=5 rss_growth_mb=nan fd_growth=0"


def test_cycle_lines_of_the_test_loop():
    c = soak.parse_cycle_line("cycle 3/10: dock=SUCCESS(0) lateral_mm=-2.1 yaw_deg=-0.13 dock_time_s=10.1 "
                              "undock=SUCCESS(0)")
    assert (c.n, c.total, c.ok) == (3, 10, True)
    assert not soak.parse_cycle_line("cycle 4/10: dock=MARKERS_LOST(3) dock_time_s=30.2 undock=- "
                                     "[markers lost]").ok
    assert not soak.parse_cycle_line("cycle 5/10: dock=- undock=- [move_base: far point not reached]").ok
    assert not soak.parse_cycle_line("cycle 6/10: dock=SUCCESS(0) undock=UNDOCK_TIMEOUT(7) [undock timeout]").ok
    # A later test loop may add fields (a charge step) between them.
    assert soak.parse_cycle_line("cycle 7/inf: dock=SUCCESS(0) charge=FULL(0) charge_s=40 undock=SUCCESS(0)").ok
    assert soak.parse_cycle_line("cycle 7/inf: dock=SUCCESS(0) undock=SUCCESS(0)").total is None
    assert soak.parse_cycle_line("\x1b[0mcycle 8/10: dock=SUCCESS(0) undock=SUCCESS(0)\x1b[0m").n == 8
    assert soak.parse_cycle_line("[INFO] cycle 1/2 started") is None
    assert soak.is_result_line("RESULT docked=3/3 lateral_mm_median=2.1 yaw_deg_median=0.55")


def test_roslaunch_process_lines():
    ev = soak.parse_roslaunch_event("\x1b[31m[leela_docking_core-5] process has died [pid 1234, exit code 1, "
                                    "cmd /x/leela_docking_core __name:=leela_docking_core].\x1b[0m")
    assert (ev.kind, ev.process, ev.node, ev.exit_code) == ("died", "leela_docking_core-5", "/leela_docking_core", 1)
    ev = soak.parse_roslaunch_event("[mux_cmdvel-1] process has died [pid 99, exit code -11, cmd mux].")
    assert ev.exit_code == -11 and ev.node == "/mux_cmdvel"
    assert soak.parse_roslaunch_event("[fake_marker-4] process has finished cleanly").kind == "finished"
    assert soak.parse_roslaunch_event("[mux_cmdvel-1] restarting process").kind == "restarting"
    ev = soak.parse_roslaunch_event("=====REQUIRED process [leela_docking_testing-10] has died!")
    assert (ev.kind, ev.node) == ("required", "/leela_docking_testing")
    assert soak.parse_roslaunch_event("process[leela_simulator-2]: started with pid [123]") is None
    assert soak.node_of_process("robot/arm_ctrl-12") == "/robot/arm_ctrl"


def test_cycle_success_from_the_results_file():
    assert soak.cycle_succeeded({"docked": True, "dock_result": 0, "undock_result": 0})
    assert not soak.cycle_succeeded({"docked": True, "undock_result": 7, "failure": "undock timeout"})
    assert not soak.cycle_succeeded({"docked": False, "dock_result": 3, "undock_result": None})
    assert not soak.cycle_succeeded({"docked": True, "undock_result": 0, "failure": "battery not charged"})
    # An explicit verdict of a later test loop wins.
    assert not soak.cycle_succeeded({"docked": True, "undock_result": 0, "success": False})
    assert soak.cycle_succeeded({"success": True})


def test_progress_line():
    line = soak.progress_line(12, 1000, 11, 130.0, since_first=(1, 13.0), worst=("/leela_simulator", 1.25, 2))
    assert line.startswith("soak: cycle 12/1000 ok 11 failed 1 | 2m10s, 10.6 s/cycle, ETA 2h55m")
    assert line.endswith("max rss +1.2 MB (/leela_simulator), max fds +2")
    assert "ETA ?" in soak.progress_line(0, 5, 0, 3.0)
    assert [soak.format_duration(s) for s in (5, 65, 3725, math.nan)] == ["5s", "1m05s", "1h02m", "?"]
    t = tracker_of_a_run()
    assert soak.running_worst(t, 1, 4) == ("/leela_docking_testing", pytest.approx(9.0), 3)
    assert soak.running_worst(soak.GraphTracker(), 1) is None


def test_results_json_and_plot(tmp_path):
    t = tracker_of_a_run()
    t.observe("/late", stats(), 5, 50.0)    # appeared after the end sample: unmeasured
    s = soak.summarize(t, 5, 5, 5, 1)
    data = soak.results_json(s, t, {"command": ["roslaunch"]})
    path = str(tmp_path / "soak.json")
    soak.write_json(path, data)
    back = json.load(open(path))
    assert back["result"] == soak.result_line(s) and back["unmeasured"] == ["/late"]
    node = back["nodes"]["/leela_docking_testing"]
    assert node["graph_node"] and node["rss_growth_mb"] == pytest.approx(9.0) and len(node["samples"]) == 6
    assert node["samples"][0] == [0, 0.0, 10, 49000, 20, 5]
    assert back["nodes"]["rosmaster"]["graph_node"] is False
    assert back["nodes"]["/late"]["rss_growth_mb"] is None
    pytest.importorskip("matplotlib")
    png = tmp_path / "soak.png"
    soak.plot_soak(t, 1, 4, str(png))
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10000
