"""What the camera adds to the scene's light: motion blur (a line kernel), vignetting and gain,
the exposure's saturation at 255, and sensor noise.

Images are uint8 in display encoding (255 * linear^(1/gamma)); pixels follow OpenCV; grey
levels are of the 8-bit output.
"""
from __future__ import annotations

import math
from typing import Optional, Tuple

import cv2
import numpy as np

from ...camera.model import CameraModel
from .params import RenderParams

# cv2.COLOR_BGR2GRAY's weights, and how much of a channel's independent noise survives in grey.
GRAY_WEIGHTS = (0.114, 0.587, 0.299)
GRAY_NOISE_FACTOR = math.sqrt(sum(w * w for w in GRAY_WEIGHTS))


def motion_kernel(motion: Tuple[float, float]) -> Optional[np.ndarray]:
    """Line kernel (for cv2.filter2D, anchor at its centre) that smears each point along
    ``-motion`` px, i.e. back to where it was at the start of the exposure; None when the motion
    is under a tenth of a pixel. Anti-aliased by bilinear splatting of points along the line."""
    mx, my = float(motion[0]), float(motion[1])
    length = math.hypot(mx, my)
    if not length > 0.1:
        return None
    r = int(math.ceil(length)) + 1
    k = np.zeros((2 * r + 1, 2 * r + 1), np.float32)
    n = max(2, int(math.ceil(4 * length)))
    for lam in (np.arange(n) + 0.5) / n:
        # filter2D correlates: dst(p) = sum k(q) src(p + q - anchor); a sample at offset
        # +lam * motion puts the source's point p_t at p_t - lam * motion.
        x, y = r + lam * mx, r + lam * my
        x0, y0 = int(math.floor(x)), int(math.floor(y))
        fx, fy = x - x0, y - y0
        k[y0, x0] += (1 - fx) * (1 - fy)
        k[y0, x0 + 1] += fx * (1 - fy)
        k[y0 + 1, x0] += (1 - fx) * fy
        k[y0 + 1, x0 + 1] += fx * fy
    return k / k.sum()


def blur(img: np.ndarray, kernel: np.ndarray, border: int) -> np.ndarray:
    """cv2.filter2D with ``motion_kernel``'s kernel cut to its non-zero rows and columns (the
    anchor moved with them): a line is thin, so this costs a fraction of the square kernel."""
    rows, cols = np.nonzero(np.any(kernel != 0, axis=1))[0], np.nonzero(np.any(kernel != 0, axis=0))[0]
    r = kernel.shape[0] // 2
    cut = kernel[rows[0]:rows[-1] + 1, cols[0]:cols[-1] + 1]
    return cv2.filter2D(img, -1, cut, anchor=(r - int(cols[0]), r - int(rows[0])), borderType=border)


class CameraEffects:
    """Vignetting, exposure and noise of ``camera``'s frames: the gain maps of ``light_gain`` and
    ``vignetting``, then gaussian + shot-like noise (sigma^2 = noise_sigma^2 + shot_noise *
    value, grey levels) from a pool of gaussian samples (seeded ``seed + 2``) read at a random
    offset per frame: two numbers of the caller's generator, no other random-number generation."""

    def __init__(self, camera: CameraModel, params: RenderParams):
        p = params
        w, h = self.width, self.height = camera.width, camera.height
        k = camera.matrix
        # Vignetting (x 128 fixed point for cv2.multiply with saturation), exposure LUT, noise.
        xx, yy = np.meshgrid((np.arange(w) - k[0, 2]) / (w / 2.0), (np.arange(h) - k[1, 2]) / (h / 2.0))
        r2 = (xx ** 2 + yy ** 2) / 2.0
        # Exposure: light_gain and vignetting (a loss of light v) scale linear light, so the
        # display-encoded image by (gain * v)^(1/gamma); the uint8 saturation is the clipping.
        self.gain_map = self.gain_map_gray = None
        if p.vignetting > 0 or p.light_gain != 1.0:
            v = (p.light_gain * np.clip(1.0 - p.vignetting * r2, 0.0, 1.0)) ** (1.0 / p.gamma)
            self.gain_map_gray = np.ascontiguousarray(v.astype(np.float32))
            self.gain_map = cv2.merge([self.gain_map_gray] * 3)
        self.sigma_lut = np.sqrt(p.noise_sigma ** 2 + p.shot_noise * np.arange(256)).astype(np.float32)
        # Independent noise in B, G, R averages down in their grey (0.114 B + 0.587 G + 0.299 R):
        # sigma times the root of the sum of the squared weights.
        self.sigma_lut_gray = (self.sigma_lut * GRAY_NOISE_FACTOR).astype(np.float32)
        self.noisy = p.noise_sigma > 0 or p.shot_noise > 0
        self.noise_pool = None
        if self.noisy:
            self.noise_pool = np.random.default_rng(p.seed + 2).standard_normal(
                (h + h // 2, 3 * w + 96), dtype=np.float32)

    def skip(self, rng: np.random.Generator) -> None:
        """Draw a frame's random numbers from ``rng`` without an image (a frame not rendered)."""
        if self.noisy:
            self._noise_offset(rng)

    def _noise_offset(self, rng: np.random.Generator) -> Tuple[int, int]:
        """This frame's place in the noise pool (row, column): two random numbers per frame."""
        h, w = self.height, self.width
        oy = int(rng.integers(0, self.noise_pool.shape[0] - h + 1))
        ox = int(rng.integers(0, self.noise_pool.shape[1] - 3 * w + 1))
        return oy, ox

    def apply(self, img: np.ndarray, rng: np.random.Generator, gray: bool = False,
              window: Optional[Tuple[int, int, int, int]] = None) -> np.ndarray:
        """Vignetting, exposure and noise (drawn from ``rng``) of the pixels ``window`` (x0, y0,
        x1, y1 px; default the whole frame) of a BGR image, or a grey one with ``gray``."""
        wx0, wy0, wx1, wy1 = window or (0, 0, self.width, self.height)
        gain = self.gain_map_gray if gray else self.gain_map
        if gain is not None:
            img = cv2.multiply(img, gain[wy0:wy1, wx0:wx1], dtype=cv2.CV_8U)
        if self.noisy:
            oy, ox = self._noise_offset(rng)
            c = 1 if gray else 3                              # pool columns per pixel
            noise = self.noise_pool[oy + wy0:oy + wy1, ox + c * wx0:ox + c * wx1]
            flat = img.reshape(wy1 - wy0, c * (wx1 - wx0))
            sigma = cv2.LUT(flat, self.sigma_lut_gray if gray else self.sigma_lut)
            img = cv2.add(flat, cv2.multiply(noise, sigma), dtype=cv2.CV_8U).reshape(img.shape)
        return img
