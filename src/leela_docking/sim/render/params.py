"""The renderer's parameters and those of nodes/camera_renderer: their defaults are written to
config/camera_renderer.yaml from here (``leela_docking.params.config_files``)."""
from __future__ import annotations

from dataclasses import dataclass

import cv2

from ...core.config import in_range, non_negative, one_of, positive, probability
from ...core.station import body_home


@dataclass
class RenderParams:
    """Scene, lighting and camera effects (config/camera_renderer.yaml ``camera_renderer/render``,
    written from here). Reflectances are linear (0 black .. 1 white); grey levels are of the
    8-bit output."""

    # Markers: "" draws each station's own dictionary (config/stations.yaml), which the detector
    # reads too; a cv2.aruco name here overrides it for experiments.
    dictionary: str = ""                 # cv2.aruco dictionary; "" = each station's own
    marker_border_bits: int = 1          # cells, black border of each marker pattern
    quiet_zone: float = 0.01             # m, white margin around each marker's (50 mm) black square
    # The stations' boxes (face_width x depth x height) and the walls behind them (wall_gap) are
    # each station's own, in config/stations.yaml.
    face_reflectance: float = 0.35       # 1, station face and body (grey)
    marker_white: float = 0.85           # 1, paper white
    marker_black: float = 0.04           # 1, printed black
    clutter: int = 14                    # 1, number of posters, sockets, boxes, stains, papers and cables
                                         #   painted on the walls and the floor
    seed: int = 0                        # 1, textures; the per-frame noise uses seed + 1
    # Light: illumination = light_gain * (1 + gradient . p), p in the map (m).
    light_gain: float = 1.0              # 1, global illumination (with the exposure: > 1 saturates whites)
    light_gradient_x: float = 0.05       # 1/m, relative change of illumination along map x
    light_gradient_y: float = -0.08      # 1/m, ... along map y
    light_gradient_z: float = -0.15      # 1/m, ... with height: darker up the wall (lamps, desk shadows)
    vignetting: float = 0.25             # 1, relative light loss at the image corners
    gamma: float = 2.2                   # 1, output = 255 * (light * reflectance)^(1/gamma), clipped at 255
    # Motion blur: the frame integrates the exposure; at 0.15 rad/s a 20 ms exposure smears 4 px.
    exposure_time: float = 0.02          # s, motion blur integrates over this
    # Sensor noise, sigma^2 = noise_sigma^2 + shot_noise * grey level.
    noise_sigma: float = 2.0             # grey levels, gaussian (read) noise
    shot_noise: float = 0.06             # grey levels, variance added per grey level of signal
    # Cost: the face region only is rendered finely; the background at 1/background_scale.
    supersample: int = 2                 # 1, subsamples per pixel side (face region, then averaged)
                                         #   while the markers are small ...
    supersample_below: float = 50.0      # px, ... i.e. while the largest marker side is shorter than this
    background_scale: int = 2            # 1, background rendered at 1/scale resolution


def _dictionary_name(v):
    return None if v == "" or (isinstance(getattr(cv2.aruco, v, None), int) and v.startswith("DICT_")) \
        else "must be '' (the station's) or a cv2.aruco predefined dictionary (DICT_APRILTAG_36h11, ...)"


RENDER_CHECKS = {
    "dictionary": _dictionary_name,
    "marker_border_bits": in_range(1, 4),
    "quiet_zone": non_negative,
    "face_reflectance": probability,
    "marker_white": probability,
    "marker_black": probability,
    "clutter": non_negative,
    "light_gain": positive,
    "vignetting": in_range(0, 1, high_open=True),
    "gamma": positive,
    "exposure_time": non_negative,
    "noise_sigma": non_negative,
    "shot_noise": non_negative,
    "supersample": in_range(1, 4),
    "supersample_below": non_negative,
    "background_scale": in_range(1, 8),
}


# Former parameters of camera_renderer/render: the stations' bodies are their own now.
RENDER_MOVED = {"face_width": body_home("face_width"), "face_height": body_home("height"),
                "station_depth": body_home("depth") + " and its wall_gap (the wall behind it)"}


def check_params(params: RenderParams) -> None:
    """Raise ValueError naming the first bad parameter (the node checks with the same table)."""
    for name, check in RENDER_CHECKS.items():
        problem = check(getattr(params, name))
        if problem:
            raise ValueError(f"{name}: {problem}, got {getattr(params, name)!r}")


@dataclass
class CameraRendererNodeParams:
    """Rate, encoding, frames and camera mount of nodes/camera_renderer (its private namespace,
    config/camera_renderer.yaml ``camera_renderer``, written from here)."""

    # stations_file: set by the launch file (default: this package's config/stations.yaml)
    rate: float = 14.0                    # Hz (sim), frame rate (thesis: 14 Hz webcam)
    encoding: str = "bgr8"                # bgr8 (a webcam) or mono8
    map_frame: str = "map"                # the simulator's map -> base_link is the ground truth
    base_frame: str = "base_link"
    camera_frame: str = "camera_optical_frame"
    camera_info_file: str = ""            # "" = this package's config/camera_info.yaml (as the detector's)
    # The real camera sits a little off its calibrated mount: one error per run, drawn from these
    # sigmas (as fake_marker's camera/mount_*); it shows as lateral error at contact.
    mount_yaw_error_deg: float = 0.5      # deg, sigma of the camera's yaw off the nominal mount
    mount_lateral_error: float = 0.002    # m, sigma of its sideways offset
    mount_seed: int = 0                   # 1, seed of the mount error drawn once at start


CAMERA_RENDERER_NODE_CHECKS = {
    "mount_yaw_error_deg": non_negative,
    "mount_lateral_error": non_negative,
    "rate": in_range(0, 100, low_open=True),
    "encoding": one_of(("bgr8", "mono8"), "must be bgr8 or mono8"),
}
