"""bench/detector_idle's measurement (run it through ``bash bench/detector_idle``; see that file).

What an idle marker detector saves: nodes/marker_detector as it runs on the robot, fed the
simulator's rendered camera, its CPU time per wall second read from /proc/<pid>/stat (utime +
stime of its process, every thread) over each case's window.

Frames: rendered once before the runs by the simulator's camera (sim/render with the defaults of
config/camera_renderer.yaml and config/camera_info.yaml: 1280x720 with distortion, noise,
vignetting, motion blur), published by this process as cv_camera does (sensor_msgs/Image bgr8 on
cv_camera/image_raw, CameraInfo on cv_camera/camera_info) at the thesis' 14 Hz, looped:

- "room": the robot 1.5 m in front of room301 turned away from it, turning slowly: no station
  in view (what the camera sees most of the day: no marker, so an ``always`` detector runs a
  whole-frame search, its coarse pass and then full resolution, on every frame);
- "dock": a drive-in from 1.0 m to 0.3 m in front of room301's centre marker at 0.2 m/s, the
  bearing shrinking from 20 deg (bench/detector's drive-ins): the markers tracked in their ROI.

The docking action is this process's own actionlib SimpleActionServer on /leela_docking (the
core's name; its execute callback holds a goal until the case ends), so the detector sees what
it sees on the robot: actionlib's status at 5 Hz on leela_docking/status and the goal message
on leela_docking/goal. (The real core would abort without odometry; the detector's load is the
frames it searches, not who drives.)

Cases (each: ``--settle`` s, then ``--seconds`` s measured), three detector processes in turn on
one ROS master of the bench's own (a free port):

1. ``always``, no goal, room frames;
2. ``always``, a dock goal active, dock frames;
3. ``while_docking`` with ``unsubscribe_idle: false``, no goal, room frames: idle, each frame
   dropped at the callback's top (rospy still reads and deserialises it);
4. the same detector, a dock goal active, dock frames;
5. ``while_docking`` as shipped (``unsubscribe_idle: true``), no goal: idle, the image
   subscription dropped (no image bytes reach the process);
6. the same detector, a dock goal active, dock frames.

For 4 and 6 also the time from sending the goal to the first ArMarkers listing the station's
markers (the goal message enables, the subscription of 6 is made again then, and the next frame
is searched in full).

Checks (exit 1 when one fails): case 1 publishes an ArMarkers for most frames; 3 and 5 publish
none while their /diagnostics say idle and why (3: most frames counted skipped idle; 5: the
image subscription dropped); 2, 4 and 6 publish the station's markers for most frames; no
detector dies.
"""
from __future__ import annotations

import argparse
import math
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from typing import Dict, List, Optional

from ros_xmlrpc import free_port  # bench/ros_xmlrpc.py, beside this script

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
RATE = 14.0                       # Hz, the thesis' camera (cv_camera rate in leela_docking_301.launch)
NODE = "/marker_detector"


# -- frames ----------------------------------------------------------------------------------
def render_frames():
    """(camera_info msg, {"room": [Image], "dock": [Image]}) rendered by sim/render."""
    import cv2
    from sensor_msgs.msg import CameraInfo, Image

    from leela_docking.analysis import scene
    from leela_docking.camera.detector import stations_dictionary
    from leela_docking.camera.model import CameraModel
    from leela_docking.sim.render.params import RenderParams
    from leela_docking.sim.render.renderer import CameraRenderer
    from leela_docking.core.station import StationDatabase
    from detector_bench import drive_in, interpolate   # bench/detector's drive-in, beside this script

    cv2.setNumThreads(1)
    db = StationDatabase.from_yaml_file(os.path.join(REPO, "config", "stations.yaml"))
    station = scene.at_origin(db.get("room301"))
    camera = CameraModel.from_yaml_file(os.path.join(REPO, "config", "camera_info.yaml"))
    renderer = CameraRenderer(camera, [station], RenderParams(dictionary=stations_dictionary(db)))
    exposure = renderer.params.exposure_time

    def image(bgr) -> Image:
        msg = Image()
        msg.header.frame_id = "camera_optical_frame"
        msg.height, msg.width = bgr.shape[:2]
        msg.encoding, msg.step = "bgr8", 3 * bgr.shape[1]
        msg.data = bgr.tobytes()
        return msg

    def frames(poses):
        out = []
        for k, pose in enumerate(poses):
            # The motion blur: the pose one exposure before this frame's (bench/detector's way).
            prev = interpolate(poses[k - 1], pose, 1.0 - exposure * RATE) if k else None
            out.append(image(renderer.render(pose, prev)))
        return out

    away = scene.camera_view(station, 1.5)
    room = [scene.turned(away, math.pi + math.radians(10.0) * math.sin(2 * math.pi * k / 28)) for k in range(28)]
    dock = drive_in(station, 20.0, 0.2, 0.0)
    info = CameraInfo()
    info.header.frame_id = "camera_optical_frame"
    info.width, info.height = camera.width, camera.height
    info.distortion_model = camera.distortion_model
    info.D, info.K, info.R, info.P = list(camera.D), list(camera.K), list(camera.R), list(camera.P)
    return info, {"room": frames(room), "dock": frames(dock)}


# -- processes -------------------------------------------------------------------------------
def cpu_seconds(pid: int) -> Optional[float]:
    """utime + stime (s) of process ``pid``, every thread; None when it is gone."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            rest = f.read().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(rest[11]) + int(rest[12])) / os.sysconf("SC_CLK_TCK")


class Child:
    """A process of the bench's own (its own session: Ctrl-C reaches the bench, which stops it)."""

    def __init__(self, label: str, cmd: List[str], env: Dict[str, str], log_path: str):
        self.label = label
        self.log_path = log_path
        self.log = open(log_path, "w")
        self.proc = subprocess.Popen(cmd, stdout=self.log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                     env=env, start_new_session=True)

    @property
    def pid(self) -> int:
        return self.proc.pid

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self) -> None:
        for sig, wait in ((signal.SIGINT, 10.0), (signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
            if self.proc.poll() is not None:
                break
            try:
                self.proc.send_signal(sig)
            except ProcessLookupError:
                break
            try:
                self.proc.wait(wait)
            except subprocess.TimeoutExpired:
                pass
        self.log.close()


@dataclass
class Case:
    label: str
    detector: str                 # the detector process's label
    cpu: float = math.nan         # s of CPU per s of wall time
    frames: int = 0               # images published in the window
    messages: int = 0             # ArMarkers received in the window
    with_markers: int = 0         # ... listing the station's markers
    skipped: Optional[int] = None  # frames skipped idle in the window (diagnostics)
    state: str = ""               # /diagnostics' message at the window's end
    goal_latency: Optional[float] = None   # s from sending the goal to the first markers
    problems: List[str] = field(default_factory=list)


# -- the bench ---------------------------------------------------------------------------------
class Bench:
    def __init__(self, args, info, frames, out_dir: str):
        import actionlib
        import rospy
        from diagnostic_msgs.msg import DiagnosticArray
        from sensor_msgs.msg import CameraInfo, Image

        from leela_docking.msg import ArMarkers, leela_dockingAction

        self.rospy = rospy
        self.args = args
        self.frames = frames
        self.out_dir = out_dir
        self.lock = threading.Lock()
        self.sequence = frames["room"]
        self.published = 0
        self.messages = self.with_markers = 0
        self.first_markers_at: Optional[float] = None
        self.diagnostics: Dict[str, str] = {}
        self.diag_message = ""
        self.goal_done = threading.Event()
        rospy.init_node("detector_idle_bench", disable_signals=True)
        self.image_pub = rospy.Publisher("/cv_camera/image_raw", Image, queue_size=1)
        self.info_pub = rospy.Publisher("/cv_camera/camera_info", CameraInfo, queue_size=1, latch=True)
        self.info_pub.publish(info)
        rospy.Subscriber("/ar_pose_marker", ArMarkers, self.on_markers, queue_size=20)
        rospy.Subscriber("/diagnostics", DiagnosticArray, self.on_diagnostics, queue_size=10)
        self.server = actionlib.SimpleActionServer("leela_docking", leela_dockingAction,
                                                   execute_cb=self.execute, auto_start=False)
        self.server.start()
        self.client = self.new_client()
        self.running = True
        self.publisher = threading.Thread(target=self.publish_frames, daemon=True)
        self.publisher.start()

    def new_client(self):
        """A client of the bench's server. One per goal: actionlib lists a finished goal in its
        status for seconds, and a client that has moved on to a new goal logs an error for it."""
        import actionlib
        from leela_docking.msg import leela_dockingAction
        client = actionlib.SimpleActionClient("leela_docking", leela_dockingAction)
        if not client.wait_for_server(self.rospy.Duration(10.0)):
            raise RuntimeError("the bench's own action server did not come up")
        return client

    # -- inputs and outputs of the detector --------------------------------------------------
    def publish_frames(self) -> None:
        period = 1.0 / RATE
        k = 0
        next_at = time.monotonic()
        while self.running:
            with self.lock:
                sequence = self.sequence
            msg = sequence[k % len(sequence)]
            msg.header.stamp = self.rospy.Time.now()
            self.image_pub.publish(msg)
            with self.lock:
                self.published += 1
            k += 1
            next_at += period
            time.sleep(max(0.0, next_at - time.monotonic()))

    def on_markers(self, msg) -> None:
        with self.lock:
            self.messages += 1
            if msg.markers:
                self.with_markers += 1
                if self.first_markers_at is None:
                    self.first_markers_at = time.monotonic()

    def on_diagnostics(self, msg) -> None:
        for status in msg.status:
            if "marker detector" in status.name:
                with self.lock:
                    self.diag_message = status.message
                    self.diagnostics = {kv.key: kv.value for kv in status.values}

    def execute(self, _goal) -> None:
        """A docking goal that lasts until the case ends (or is preempted)."""
        from leela_docking.msg import leela_dockingResult
        while not self.goal_done.wait(0.05):
            if self.server.is_preempt_requested():
                self.server.set_preempted(leela_dockingResult(docking_result=4, message="bench: preempted"))
                return
        self.server.set_succeeded(leela_dockingResult(docking_result=0, message="bench: case over"))

    # -- a detector process ------------------------------------------------------------------
    def start_detector(self, label: str, params: Dict[str, object]) -> Child:
        import yaml
        rospy = self.rospy
        with open(os.path.join(REPO, "config", "marker_detector.yaml")) as f:
            config = yaml.safe_load(f)
        config.update(params)
        config["stations_file"] = os.path.join(REPO, "config", "stations.yaml")
        if rospy.has_param(NODE):
            rospy.delete_param(NODE)
        rospy.set_param(NODE, config)
        relay = os.path.join(REPO, ".ws", "devel", "lib", "leela_docking", "marker_detector")
        child = Child(label, [sys.executable, relay, "__name:=marker_detector"], dict(os.environ),
                      os.path.join(self.out_dir, f"marker_detector-{label}.log"))
        deadline = time.monotonic() + 60.0
        while True:
            if not child.alive():
                raise RuntimeError(f"marker_detector ({label}) ended at start (see {child.log_path})")
            try:
                rospy.wait_for_service(NODE + "/enable_detections", 0.5)
                with self.lock:
                    self.diagnostics = {}
                break
            except rospy.ROSException:
                if time.monotonic() > deadline:
                    raise RuntimeError(f"marker_detector ({label}) did not come up (see {child.log_path})")
        return child

    def wait_diagnostics(self, timeout: float = 10.0) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                if self.diagnostics:
                    return
            time.sleep(0.05)

    def skipped_now(self) -> Optional[int]:
        with self.lock:
            value = self.diagnostics.get("frames skipped idle")
        return int(value) if value is not None else None

    def run_case(self, case: Case, child: Child, frames: str, goal: bool) -> Case:
        from leela_docking.msg import leela_dockingGoal
        a = self.args
        with self.lock:
            self.sequence = self.frames[frames]
            self.first_markers_at = None
        sent = None
        if goal:
            self.goal_done.clear()
            self.client = self.new_client()
            sent = time.monotonic()
            self.client.send_goal(leela_dockingGoal(docking_command=0, station="room301"))
        time.sleep(a.settle)
        self.wait_diagnostics()
        skipped0 = self.skipped_now()
        with self.lock:
            published0, messages0, markers0 = self.published, self.messages, self.with_markers
        cpu0, t0 = cpu_seconds(child.pid), time.monotonic()
        time.sleep(a.seconds)
        cpu1, t1 = cpu_seconds(child.pid), time.monotonic()
        time.sleep(1.2)                       # the next 1 Hz diagnostics, to count the skipped frames
        skipped1 = self.skipped_now()
        with self.lock:
            case.frames = self.published - published0
            case.messages = self.messages - messages0
            case.with_markers = self.with_markers - markers0
            case.state = self.diag_message
            if sent is not None and self.first_markers_at is not None:
                case.goal_latency = self.first_markers_at - sent
        if skipped0 is not None and skipped1 is not None:
            case.skipped = skipped1 - skipped0
        if cpu0 is None or cpu1 is None or not child.alive():
            case.problems.append(f"marker_detector ({child.label}) died (see {child.log_path})")
        else:
            case.cpu = (cpu1 - cpu0) / (t1 - t0)
        if goal:
            self.goal_done.set()
            self.client.wait_for_result(self.rospy.Duration(5.0))
        return case

    def close(self) -> None:
        self.running = False
        self.goal_done.set()
        self.publisher.join(2.0)
        self.rospy.signal_shutdown("bench done")


def check(case: Case, expect: str) -> None:
    """Add the case's problems: ``expect`` "published", "idle" or "markers"."""
    if case.frames == 0:
        case.problems.append("no frame published")
        return
    if expect == "published" and case.messages < 0.5 * case.frames:
        case.problems.append(f"only {case.messages} ArMarkers for {case.frames} frames")
    if expect == "markers" and case.with_markers < 0.5 * case.frames:
        case.problems.append(f"the station's markers in only {case.with_markers} of {case.frames} frames")
    if expect == "idle":
        if case.messages:
            case.problems.append(f"{case.messages} ArMarkers published while idle")
        if case.skipped is None or case.skipped < 0.5 * case.frames:
            case.problems.append(f"diagnostics count {case.skipped} frames skipped idle of {case.frames}")
        if not case.state.startswith("idle: no docking goal active (mode while_docking)"):
            case.problems.append(f"diagnostics say {case.state!r}, not idle")
    if expect == "unsubscribed":
        if case.messages:
            case.problems.append(f"{case.messages} ArMarkers published while idle")
        if not (case.state.startswith("idle: no docking goal active (mode while_docking)")
                and case.state.endswith("images unsubscribed")):
            case.problems.append(f"diagnostics say {case.state!r}, not idle and unsubscribed")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="bash bench/detector_idle",
                                 description="CPU of marker_detector: always vs while_docking, idle and docking")
    ap.add_argument("--seconds", type=float, default=8.0, help="measured wall s per case (default %(default)s)")
    ap.add_argument("--settle", type=float, default=2.0, help="wall s before each window (default %(default)s)")
    ap.add_argument("--out", default="", help="logs (default .ws/bench/detector_idle-DATE-TIME)")
    args = ap.parse_args(argv)
    if args.seconds <= 0 or args.settle < 0:
        ap.error("--seconds must be > 0 and --settle >= 0")
    out_dir = args.out or os.path.join(REPO, ".ws", "bench", time.strftime("detector_idle-%Y%m%d-%H%M%S"))
    os.makedirs(out_dir, exist_ok=True)
    started = time.monotonic()
    load0 = os.getloadavg()[0]      # other work on the machine takes CPU from the detector
    info, frames = render_frames()
    print(f"bench/detector_idle: marker_detector fed rendered 1280x720 bgr8 frames at {RATE:g} Hz "
          f"({len(frames['room'])} room frames without a station in view, {len(frames['dock'])} of a drive-in); "
          f"{args.settle:g} s settling + {args.seconds:g} s measured per case; {os.cpu_count()} cores; "
          f"rendered in {time.monotonic() - started:.1f} s", flush=True)
    port = free_port()
    os.environ.update(ROS_MASTER_URI=f"http://127.0.0.1:{port}", ROS_HOSTNAME="127.0.0.1")
    master = Child("rosmaster", ["rosmaster", "--core", "-p", str(port)], dict(os.environ),
                   os.path.join(out_dir, "rosmaster.log"))
    children = [master]
    bench = None
    cases: List[Case] = []
    try:
        import rosgraph
        deadline = time.monotonic() + 20.0
        while not rosgraph.is_master_online():
            if time.monotonic() > deadline or not master.alive():
                raise RuntimeError(f"no ROS master on port {port} (see {master.log_path})")
            time.sleep(0.1)
        bench = Bench(args, info, frames, out_dir)
        plan = [("always", {"detect": "always"}, [("always, no goal", "room", False, "published"),
                                                  ("always, docking", "dock", True, "markers")]),
                ("subscribed", {"detect": "while_docking", "unsubscribe_idle": False},
                 [("while_docking, subscribed idle, no goal", "room", False, "idle"),
                  ("while_docking, subscribed idle, docking", "dock", True, "markers")]),
                ("shipped", {"detect": "while_docking", "unsubscribe_idle": True},
                 [("while_docking, unsubscribed idle, no goal", "room", False, "unsubscribed"),
                  ("while_docking, unsubscribed idle, docking", "dock", True, "markers")])]
        for label, params, runs in plan:
            child = bench.start_detector(label, params)
            children.append(child)
            for case_label, sequence, goal, expect in runs:
                case = bench.run_case(Case(case_label, label), child, sequence, goal)
                if expect:
                    check(case, expect)
                cases.append(case)
                latency = (f", goal -> first markers {case.goal_latency:.2f} s"
                           if case.goal_latency is not None else "")
                print(f"  {case.label:44s} cpu {case.cpu:6.3f} s/s  frames {case.frames:4d}  ArMarkers "
                      f"{case.messages:4d} (markers in {case.with_markers:4d})  skipped idle "
                      f"{'-' if case.skipped is None else case.skipped}{latency}", flush=True)
            child.stop()
    except RuntimeError as error:
        print(f"bench/detector_idle: {error}", file=sys.stderr)
        return 1
    finally:
        if bench is not None:
            bench.close()
        for child in reversed(children):
            child.stop()

    by = {c.label: c for c in cases}
    always, dock_always = by["always, no goal"], by["always, docking"]
    kept, kept_dock = by["while_docking, subscribed idle, no goal"], by["while_docking, subscribed idle, docking"]
    idle, dock = by["while_docking, unsubscribed idle, no goal"], by["while_docking, unsubscribed idle, docking"]
    print(f"\nmarker_detector CPU s per wall s ({os.cpu_count()} cores; 1.0 = one core busy), {RATE:g} Hz "
          f"1280x720 bgr8; load average {load0:.1f} at the start, {os.getloadavg()[0]:.1f} at the end:")
    print(f"{'case':44s} {'cpu s/s':>8s} {'vs always':>9s}  state at the end")
    for c in cases:
        base = always if "no goal" in c.label else dock_always
        print(f"{c.label:44s} {c.cpu:8.3f} {c.cpu / base.cpu:9.3f}  {c.state}")

    def ratio(a: Case, b: Case) -> float:
        return a.cpu / b.cpu if b.cpu > 0 else math.nan

    def latency(c: Case) -> str:
        return f"{c.goal_latency:.2f}" if c.goal_latency is not None else "-"
    print(f"\nidle without a goal / always: unsubscribed (shipped) {ratio(idle, always):.3f} "
          f"({100 * (1 - ratio(idle, always)):.0f} % saved), subscribed and dropped at the callback's top "
          f"{ratio(kept, always):.3f} ({100 * (1 - ratio(kept, always)):.0f} % saved)")
    print(f"while docking / always: unsubscribed idle {ratio(dock, dock_always):.2f}, subscribed idle "
          f"{ratio(kept_dock, dock_always):.2f}; goal sent -> first markers: unsubscribed idle {latency(dock)} s, "
          f"subscribed idle {latency(kept_dock)} s")
    problems = [f"{c.label}: {p}" for c in cases for p in c.problems]
    for p in problems:
        print(f"FAILED {p}", file=sys.stderr)
    print(f"took {time.monotonic() - started:.0f} s; logs in {os.path.relpath(out_dir, REPO)}")
    print(f"RESULT detector_idle always_cpu={always.cpu:.3f} idle_cpu={idle.cpu:.3f} "
          f"ratio={ratio(idle, always):.3f} subscribed_idle_cpu={kept.cpu:.3f} subscribed_ratio={ratio(kept, always):.3f} "
          f"dock_always_cpu={dock_always.cpu:.3f} dock_cpu={dock.cpu:.3f} goal_to_markers_s={latency(dock)} "
          f"subscribed_goal_to_markers_s={latency(kept_dock)} problems={len(problems)}")
    return 1 if problems else 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except KeyboardInterrupt:
        sys.exit(130)
