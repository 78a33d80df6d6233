"""Raw sensor_msgs/Image bytes -> the 8-bit grey image the detector reads (no cv_bridge).

Pixels: rows top to bottom, ``step`` bytes each; the grey image is height x width, uint8.
"""
from __future__ import annotations

import cv2
import numpy as np


class ImageError(ValueError):
    """An image that cannot be used: unsupported encoding, empty, or inconsistent sizes."""


# encoding -> bytes per pixel. sensor_msgs/image_encodings: "yuv422" is UYVY (U Y0 V Y1);
# "yuv422_yuy2" (newer releases) and "yuyv" are YUYV (Y0 U Y1 V); "uyvy" is UYVY.
_BYTES_PER_PIXEL = {"mono8": 1, "8UC1": 1, "mono16": 2, "16UC1": 2, "bgr8": 3, "rgb8": 3,
                    "bgra8": 4, "rgba8": 4, "yuv422": 2, "uyvy": 2, "yuv422_yuy2": 2, "yuyv": 2}
SUPPORTED_ENCODINGS = tuple(_BYTES_PER_PIXEL)


def image_to_gray(encoding: str, width: int, height: int, step: int, data,
                  is_bigendian: bool = False) -> np.ndarray:
    """The 8-bit grey image (height x width, uint8) of raw ``sensor_msgs/Image`` fields.

    ``step`` is the row length in bytes (>= width * bytes per pixel: padding is skipped).
    ``is_bigendian`` matters for the 16-bit encodings only (mono16 keeps its high byte). For
    YUV 4:2:2 the grey image is the Y plane itself (no colour conversion). Raises ImageError.
    """
    bpp = _BYTES_PER_PIXEL.get(encoding)
    if bpp is None:
        raise ImageError(f"unsupported encoding '{encoding}' (supported: {', '.join(SUPPORTED_ENCODINGS)})")
    width, height, step = int(width), int(height), int(step)
    if width <= 0 or height <= 0:
        raise ImageError(f"empty image ({width} x {height})")
    if step < width * bpp:
        raise ImageError(f"step {step} B is shorter than a row ({width} px x {bpp} B)")
    if encoding in ("yuv422", "uyvy", "yuv422_yuy2", "yuyv") and width % 2:
        raise ImageError(f"{encoding} needs an even width, got {width}")
    buffer = np.frombuffer(data, dtype=np.uint8) if not isinstance(data, np.ndarray) else data.reshape(-1).view(np.uint8)
    if buffer.size < step * height:
        raise ImageError(f"data has {buffer.size} B, {height} rows of {step} B need {step * height}")
    rows = buffer[:step * height].reshape(height, step)[:, :width * bpp]
    if bpp == 1:
        return np.ascontiguousarray(rows)
    if encoding in ("mono16", "16UC1"):
        words = rows.reshape(height, width, 2)
        return np.ascontiguousarray(words[:, :, 0 if is_bigendian else 1])
    if encoding in ("yuv422", "uyvy"):
        return np.ascontiguousarray(rows[:, 1::2])
    if encoding in ("yuv422_yuy2", "yuyv"):
        return np.ascontiguousarray(rows[:, 0::2])
    pixels = np.ascontiguousarray(rows).reshape(height, width, bpp)
    code = {"bgr8": cv2.COLOR_BGR2GRAY, "rgb8": cv2.COLOR_RGB2GRAY,
            "bgra8": cv2.COLOR_BGRA2GRAY, "rgba8": cv2.COLOR_RGBA2GRAY}[encoding]
    return cv2.cvtColor(pixels, code)
