"""The renderer's parameters (config/camera_renderer.yaml) and those of nodes/camera_renderer,
here so a unit test can check the YAML against them."""
from __future__ import annotations

from dataclasses import dataclass

import cv2

from ...config import in_range, non_negative, one_of, positive, probability
from ...station import body_home


@dataclass
class RenderParams:
    """Scene, lighting and camera effects (config/camera_renderer.yaml). Reflectances are
    linear (0 black .. 1 white); grey levels are of the 8-bit output."""

    dictionary: str = ""                 # cv2.aruco dictionary; "" = each station's own
    marker_border_bits: int = 1          # cells, black border of each marker pattern
    quiet_zone: float = 0.01             # m, white margin around each marker's black square
    face_reflectance: float = 0.35       # 1, station face and body (grey)
    marker_white: float = 0.85           # 1, paper white
    marker_black: float = 0.04           # 1, printed black
    clutter: int = 14                    # number of posters/stains/boxes painted on walls and floor
    seed: int = 0                        # textures; the per-frame noise uses seed + 1
    light_gain: float = 1.0              # 1, global illumination (x exposure: >1 saturates)
    light_gradient_x: float = 0.05       # 1/m, relative change of illumination along map x
    light_gradient_y: float = -0.08      # 1/m, ... along map y
    light_gradient_z: float = -0.15      # 1/m, ... with height (lamps, shadow under desks)
    vignetting: float = 0.25             # 1, relative light loss at the image corners
    gamma: float = 2.2                   # 1, output = 255 * (gain * linear)^(1/gamma), clipped at 255
    exposure_time: float = 0.02          # s, motion blur integrates over this
    noise_sigma: float = 2.0             # grey levels, gaussian (read) noise
    shot_noise: float = 0.06             # grey levels, variance added per grey level of signal
    supersample: int = 2                 # 1, face region rendered this many times finer, then averaged ...
    supersample_below: float = 50.0      # px, ... while the largest marker side is shorter than this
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
    """Rate, encoding, frames and camera mount of nodes/camera_renderer (its private namespace)."""

    rate: float = 14.0                    # Hz (sim time), frame rate (thesis: 14 Hz webcam)
    encoding: str = "bgr8"                # bgr8 (a webcam) or mono8
    map_frame: str = "map"                # ground truth: map -> base_link is the true pose here
    base_frame: str = "base_link"
    camera_frame: str = "camera_optical_frame"
    camera_info_file: str = ""            # "" = this package's config/camera_info.yaml
    # The real camera sits a little off its calibrated mount (as fake_marker's camera/mount_*).
    mount_yaw_error_deg: float = 0.5      # deg, sigma of the camera's yaw off the nominal mount
    mount_lateral_error: float = 0.002    # m, sigma of its sideways offset
    mount_seed: int = 0                   # 1, seed of the mount error drawn once at start


CAMERA_RENDERER_NODE_CHECKS = {
    "mount_yaw_error_deg": non_negative,
    "mount_lateral_error": non_negative,
    "rate": in_range(0, 100, low_open=True),
    "encoding": one_of(("bgr8", "mono8"), "must be bgr8 or mono8"),
}
