"""The rendered camera in one process: the simulator's renderer (sim/render) and the real
marker detector (camera/detector.py) frame by frame, for the lockstep world of bench/verify
(``--camera rendered``: a ``lockstep.CameraSource``). No ROS.

What it returns per frame is what the ROS pair ``camera_renderer`` -> ``marker_detector`` puts
on /ar_pose_marker (``camera.detector.published_markers``, the one conversion both use). Modes:

- ``"bgr"``: exactly the nodes' images: a BGR frame (camera_renderer, encoding bgr8), made grey
  by ``image_to_gray`` (marker_detector), the detector on the whole of it;
- ``"gray"``: the grey frame rendered directly (``CameraRenderer.render(gray=True)``: the BGR
  frame's grey up to rounding, with the noise that survives the conversion; about a third of the
  cost);
- ``"fast"`` (default): ``"gray"``, but only the pixels the detector reads: while it tracks the
  station it searches the region around the last detection only (``MarkerDetector.planned_roi``),
  so only that region is rendered; when it needs more (a full search every
  ``full_search_period`` frames, or the region lost the markers) the whole frame is rendered,
  with the same noise. The region's pixels are the whole frame's, bit for bit, so the
  detections are those of ``"gray"`` (test_sim_rendered_camera, bash bench/render). A frame in
  which no marker can be seen (none in front of the camera and facing it with its corners in
  the image, grown by the motion blur's length and 8 px) is not rendered at all: the detector
  is told it found nothing (``MarkerDetector.nothing_to_see``), which is what it finds in such
  an image, short of a false detection in the room's clutter (none in our tests).

Frames: ``map_T_camera`` is the camera optical frame (REP-103) in the map, the true camera,
i.e. with its mount error as camera_renderer composes it (base pose, mount, ``mount_error``);
the poses returned are camera_T_marker (msg/ArMarker.msg's marker frame). Seconds, metres.
Runs on the calling thread; set OpenCV to one thread (``camera.detector.set_threads(1)``) as the
nodes do, for a worker of one core. ``RenderedCamera.from_package`` builds the one the ROS
simulation runs (the package's config files), sharing one renderer per process.
"""
from __future__ import annotations

import math
import time
from typing import Any, Callable, Dict, Iterable, List, NamedTuple, Optional, Tuple, Union

import numpy as np

from ..camera.detector import (DETECTOR_CHECKS, DetectorParams, FrameResult, MarkerDetector, PublishedMarker,
                               published_markers)
from ..camera.images import image_to_gray
from ..camera.model import CameraModel
from ..core.config import dataclass_from_params, package_file
from ..core.geometry import Transform3D
from ..core.station import Station, StationDatabase
from .lockstep import CameraSource
from .occlusion import Occluders
from .render.params import RENDER_CHECKS, RENDER_MOVED, RenderParams
from .render.renderer import CameraRenderer

MODES = ("fast", "gray", "bgr")


class FrameTiming(NamedTuple):
    """Wall time of one ``observe``: rendering and detection (ms), what was rendered."""

    render_ms: float
    detect_ms: float
    rendered: Tuple[int, int, int, int]   # px, the region (x0, y0, x1, y1) rendered last
    full_renders: int                     # whole frames rendered (0 in "fast" mode while tracking)
    search: str                           # the detector's search (FrameResult.search)


# One renderer per scene, camera and parameters in this process (RenderedCamera.from_package):
# its textures and lens maps take seconds to build and never change.
_RENDERERS: Dict[Any, CameraRenderer] = {}


class RenderedCamera(CameraSource):
    """The station markers the camera reports, frame by frame (see the module docstring).

    ``stations``: a StationDatabase or Stations; ``camera``: the calibration the frames are
    rendered with and the detector is told (camera_renderer's camera_info); ``rng``: the frames'
    sensor noise (deterministic for a given generator state; the scene's textures come from
    ``render_params.seed``, as in the ROS simulation). Building one costs about a second
    (textures, lens maps), and the face textures are built the first time a distance needs them
    (about 6 s in all, the finest for the last 20 cm): build one per worker, ``reset`` starts a
    new run on it, or pass ``renderer``, a CameraRenderer of the same stations, camera and
    parameters, to share (the noise stays each camera's own; not from two threads at once).
    ``occluders``: the bodies besides the stations' that the frames show (a person, other
    robots; ``CameraRenderer.render(bodies=...)``), the world's once it ``set_occluders``.
    """

    uses_previous_frame = True      # the motion blur: the camera an exposure earlier

    def __init__(self, stations: Union[StationDatabase, Iterable[Station]], camera: CameraModel,
                 render_params: Optional[RenderParams] = None, detector_params: Optional[DetectorParams] = None,
                 rng: Optional[np.random.Generator] = None, mode: str = "fast",
                 renderer: Optional[CameraRenderer] = None):
        if mode not in MODES:
            raise ValueError(f"mode: must be one of {list(MODES)}, got {mode!r}")
        self.mode = mode
        self.stations = stations if isinstance(stations, StationDatabase) else StationDatabase(stations)
        self.camera = camera
        self.render_params = render_params if render_params is not None else RenderParams()
        self.detector_params = detector_params if detector_params is not None else DetectorParams()
        self.renderer = renderer if renderer is not None else \
            CameraRenderer(camera, self.stations.stations, self.render_params)
        self.detector = MarkerDetector(self.stations, self.detector_params)
        self.last_result: Optional[FrameResult] = None
        self.last_published: List[PublishedMarker] = []
        self.last_timing: Optional[FrameTiming] = None
        # This camera's noise (the renderer's own seed unless ``rng``): handed to the renderer for
        # each frame, so that cameras sharing one renderer do not share their noise.
        self.noise_rng = np.random.default_rng(self.render_params.seed + 1)
        self.occluders = Occluders()
        self.reset(rng)

    @classmethod
    def from_package(cls, stations: Union[StationDatabase, Iterable[Station]],
                     rng: Optional[np.random.Generator] = None, mode: str = "fast") -> "RenderedCamera":
        """The camera of the ROS simulation (camera:=rendered): config/camera_info.yaml, the
        render parameters of config/camera_renderer.yaml and the detector parameters of
        config/marker_detector.yaml, checked as the nodes check them (ConfigError naming the
        parameter). The renderer is built once per process for the same stations and shared."""
        import yaml  # PyYAML ships with ROS; imported here so the module loads without it

        def section(name: str, *keys: str) -> Dict[str, Any]:
            with open(package_file("config", name)) as f:
                data = yaml.safe_load(f) or {}
            for key in keys:
                data = data.get(key) or {}
            return data
        camera = CameraModel.from_yaml_file(package_file("config", "camera_info.yaml"))
        render_params = dataclass_from_params(RenderParams, section("camera_renderer.yaml", "camera_renderer", "render"),
                                              "camera_renderer/render/", RENDER_CHECKS, moved=RENDER_MOVED)
        detector_params = dataclass_from_params(DetectorParams, section("marker_detector.yaml", "detector"),
                                                "marker_detector/detector/", DETECTOR_CHECKS)
        database = stations if isinstance(stations, StationDatabase) else StationDatabase(stations)
        key = (database.stations, camera, repr(render_params))
        if key not in _RENDERERS:
            _RENDERERS[key] = CameraRenderer(camera, database.stations, render_params)
        return cls(database, camera, render_params, detector_params, rng, mode, renderer=_RENDERERS[key])

    def reset(self, rng: Optional[np.random.Generator] = None) -> None:
        """A new run: the detector forgets what it tracked; with ``rng``, the noise is drawn from
        a generator seeded from it (else it goes on)."""
        self.detector.reset()
        if rng is not None:
            self.noise_rng = np.random.default_rng(int(rng.integers(0, 2 ** 63 - 1)))
        self.last_result = None
        self.last_published = []
        self.last_timing = None

    def observe(self, map_T_camera: Transform3D, previous_map_T_camera: Optional[Transform3D],
                angular_speed: float, stamp: float) -> List[Tuple[int, Transform3D]]:
        """One frame taken at ``stamp`` (s) from ``map_T_camera``; ``previous_map_T_camera`` is
        the camera an exposure (``render_params.exposure_time``) earlier, for the motion blur, or
        None (no blur; camera_renderer's first frames). ``angular_speed`` (rad/s) is not used:
        the blur is rendered from the two poses (it is CameraSource's, for the fake camera).
        Returns (marker id, camera_T_marker) of every marker published for the frame
        (``last_published`` adds the confidence)."""
        r, det = self.renderer, self.detector
        r.rng = self.noise_rng
        bodies = self.occluders.prisms()
        camera = self.camera
        t0 = time.perf_counter()
        full_renders = 0
        full_frame: Optional[Callable[[], np.ndarray]] = None   # the whole frame, if the detector asks
        inside_s = 0.0          # s, a whole frame rendered while the detector runs
        if self.mode == "fast" and not self._markers_may_be_seen(map_T_camera, previous_map_T_camera):
            r.skip_frame()                                # its noise drawn all the same
            t1 = time.perf_counter()
            result = det.nothing_to_see(camera.width, camera.height)
            self.last_result, self.last_published = result, []
            self.last_timing = FrameTiming(1e3 * (t1 - t0), 1e3 * (time.perf_counter() - t1), (0, 0, 0, 0), 0,
                                           result.search)
            return []
        if self.mode == "bgr":
            bgr = r.render(map_T_camera, previous_map_T_camera, bodies=bodies)
            gray = image_to_gray("bgr8", camera.width, camera.height, 3 * camera.width, bgr)
            full_renders = 1
        else:
            region = det.planned_roi() if self.mode == "fast" else None
            noise_state = r.rng.bit_generator.state
            gray = r.render(map_T_camera, previous_map_T_camera, gray=True, region=region, bodies=bodies)
            if region is None:
                full_renders = 1
            else:
                def whole() -> np.ndarray:
                    # The same frame whole: the same noise (its offset drawn again from the same
                    # state), so the region's pixels stay what the detector saw and the noise
                    # of the next frames is what it would have been.
                    nonlocal full_renders, inside_s
                    t = time.perf_counter()
                    r.rng.bit_generator.state = noise_state
                    frame = r.render(map_T_camera, previous_map_T_camera, gray=True, bodies=bodies)
                    full_renders += 1
                    inside_s += time.perf_counter() - t
                    return frame
                full_frame = whole
        t1 = time.perf_counter()
        result = det.process(gray, self.camera, stamp, full_frame=full_frame)
        t2 = time.perf_counter()
        render_s = t1 - t0 + inside_s
        detect_s = t2 - t1 - inside_s
        self.last_result = result
        self.last_published = published_markers(result, self.detector_params.max_reprojection_error)
        self.last_timing = FrameTiming(1e3 * render_s, 1e3 * detect_s, r.last_window, full_renders, result.search)
        return [(m.marker_id, m.camera_T_marker) for m in self.last_published]

    def _markers_may_be_seen(self, map_T_camera: Transform3D, previous_map_T_camera: Optional[Transform3D]) -> bool:
        """Whether some marker is in front of the camera and facing it with all its corners in
        the image grown by the blur's length (the blurred marker lies between its two places)
        and 8 px (the detector drops a marker with a corner within ``border_margin`` of the
        border, and it finds none that is cut). Bodies in front of the markers (``occluders``,
        the other stations) are not asked about: a frame they hide the markers in is rendered,
        and the detector finds in it what the image shows (so the skip stays exact)."""
        r = self.renderer
        motion = (0.0, 0.0)
        if self.render_params.exposure_time > 0 and previous_map_T_camera is not None:
            motion = r.image_motion(map_T_camera, previous_map_T_camera)
        return bool(r.marker_corners(map_T_camera, margin=math.hypot(*motion) + 8.0))
