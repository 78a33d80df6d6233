"""A printable sheet of a station's markers, as PDF and PNG at exact physical size (SPEC 6).

From the station YAML: the station's markers as they sit on its face seen from the front (a
viewer facing the station: station +y is on the viewer's RIGHT, z up), each the black square of
``marker_size`` with a white quiet zone, at their configured centre spacing and relative heights;
their ids above them; corner cut marks around the strip of markers; ticks at the marker centres
and at the centre marker's height; a 100 mm scale-check line; the centre marker's height above the
floor, and the note to print at 100 %.

    python3 -m leela_docking.marker_sheet [--station room301] [--stations-file config/stations.yaml]
        [--page A4] [--orientation auto] [--dpi 600] [--out-dir DIR] [--formats pdf,png]

Layout (``layout_sheet``) is pure geometry in millimetres on the page (origin top-left, x right,
y down) and needs neither ROS nor OpenCV; the marker patterns come from
``cv2.aruco.generateImageMarker`` (``marker_pattern``), i.e. the images the detector expects with
``official_apriltag_images: false``. Both outputs are written here without extra dependencies:

- PDF (``pdf_bytes``): one vector page, each marker one filled path of its black modules (exact
  mm, no resampling, no seams), text in the standard Helvetica fonts, and the viewer preference
  ``/PrintScaling /None`` so print dialogs default to actual size.
- PNG (``rasterise`` + ``png_bytes``): the same page, every rectangle rasterised by its exact area
  coverage, 8-bit grey, with the DPI in the pHYs chunk (printing at that DPI gives the true size).
  Text through matplotlib's FreeType (Liberation Sans, Helvetica's metrics, when installed, else
  DejaVu Sans), or OpenCV's Hershey font without matplotlib.

A sheet that does not fit the page in either orientation is an error naming the page (no tiling:
one sheet keeps the markers' relative placement exact).
"""
from __future__ import annotations

import argparse
import math
import os
import re
import struct
import sys
import zlib
from dataclasses import dataclass
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

from .config import package_file
from .errors import ConfigError
from .station import Station, StationDatabase

MM_PER_INCH = 25.4
PT_PER_MM = 72.0 / MM_PER_INCH

# Portrait width x height, mm.
PAGE_SIZES = {"A3": (297.0, 420.0), "A4": (210.0, 297.0), "A5": (148.0, 210.0),
              "LETTER": (215.9, 279.4), "LEGAL": (215.9, 355.6)}

DEFAULT_STATIONS_FILE = package_file("config", "stations.yaml")

# Advance widths (1/1000 em) of ASCII 32..126 in the standard PDF fonts (Adobe AFM files).
_HELVETICA = (
    278, 278, 355, 556, 556, 889, 667, 222, 333, 333, 389, 584, 278, 333, 278, 278, 556, 556, 556,
    556, 556, 556, 556, 556, 556, 556, 278, 278, 584, 584, 584, 556, 1015, 667, 667, 722, 722, 667,
    611, 778, 722, 278, 500, 667, 556, 833, 722, 778, 667, 778, 722, 667, 611, 722, 667, 944, 667,
    667, 611, 278, 278, 278, 469, 556, 222, 556, 556, 500, 556, 556, 278, 556, 556, 222, 222, 500,
    222, 833, 556, 556, 556, 556, 333, 500, 278, 556, 500, 722, 500, 500, 500, 334, 260, 334, 584)
_HELVETICA_BOLD = (
    278, 333, 474, 556, 556, 889, 722, 278, 333, 333, 389, 584, 278, 333, 278, 278, 556, 556, 556,
    556, 556, 556, 556, 556, 556, 556, 333, 333, 584, 584, 584, 611, 975, 722, 722, 722, 722, 667,
    611, 778, 722, 278, 556, 722, 611, 833, 722, 778, 667, 778, 722, 667, 611, 722, 667, 944, 667,
    667, 611, 333, 278, 333, 584, 556, 278, 556, 611, 556, 611, 556, 333, 611, 611, 278, 278, 556,
    278, 889, 611, 611, 611, 611, 389, 556, 333, 611, 556, 778, 556, 556, 500, 389, 280, 389, 584)
CAP_HEIGHT = 0.718   # Helvetica cap height, em


class SheetError(ValueError):
    """A sheet that cannot be made: unknown page or dictionary, or markers that do not fit."""


# --------------------------------------------------------------------------------------------
# Layout (pure geometry, mm on the page: origin top-left, x right, y down)
# --------------------------------------------------------------------------------------------

Rect = Tuple[float, float, float, float]   # x, y (top-left corner), width, height; mm


@dataclass(frozen=True)
class Shape:
    """Rectangles filled together in one grey level (0 black .. 1 white): one PDF path."""

    rects: Tuple[Rect, ...]
    gray: float = 0.0
    kind: str = ""          # "marker", "cut", "tick", "scale"


@dataclass(frozen=True)
class Text:
    """One line of text; ``y`` is the baseline, ``size`` the font size (em), both mm."""

    x: float
    y: float
    size: float
    text: str
    align: str = "left"     # left | centre | right (about x)
    bold: bool = False
    gray: float = 0.0


@dataclass(frozen=True)
class PlacedMarker:
    """A marker on the page: id, centre (mm), side of the black square (mm), modules per side."""

    id: int
    x: float
    y: float
    size: float
    cells: int


@dataclass(frozen=True)
class SheetLayout:
    station: str
    page: str                                  # e.g. "A4"
    orientation: str                           # portrait | landscape
    width: float                               # page, mm
    height: float
    markers: Tuple[PlacedMarker, ...]          # left to right on the page
    strip: Rect                                # what is cut out: markers + quiet zones
    scale_line: Tuple[float, float, float]     # x of the left end tick's centre, y of the bar, length; mm
    shapes: Tuple[Shape, ...]
    texts: Tuple[Text, ...]


@dataclass(frozen=True)
class SheetParams:
    quiet_zone: float = 10.0       # mm, white margin around each black square (sim: render quiet_zone)
    border_bits: int = 1           # cells of black border (the detector's markerBorderBits)
    printer_margin: float = 5.0    # mm, nothing is drawn closer to the page edge
    scale_length: float = 100.0    # mm, the scale-check line
    cut_gap: float = 2.0           # mm, between the strip edge and its cut marks / ticks
    cut_length: float = 5.0        # mm, cut mark length
    tick_length: float = 4.0       # mm, centre ticks
    line_width: float = 0.25       # mm, cut marks and ticks
    scale_width: float = 0.3       # mm, the scale line


def page_size(page: str) -> Tuple[str, float, float]:
    """(name, portrait width, portrait height) in mm of "A4", "letter", ... or "WIDTHxHEIGHT" (mm)."""
    key = page.strip().upper()
    if key in PAGE_SIZES:
        w, h = PAGE_SIZES[key]
        return (key if key.startswith("A") else key.capitalize()), w, h
    m = re.fullmatch(r"(\d+(?:\.\d+)?)\s*[X]\s*(\d+(?:\.\d+)?)(?:\s*MM)?", key)
    if m and float(m.group(1)) > 0 and float(m.group(2)) > 0:
        w, h = float(m.group(1)), float(m.group(2))
        return f"{fmt_mm(w)} x {fmt_mm(h)} mm", min(w, h), max(w, h)
    raise SheetError(f"unknown page size '{page}' (one of {', '.join(PAGE_SIZES)} or WIDTHxHEIGHT in mm)")


def fmt_mm(v: float) -> str:
    """A length in mm to 0.1 mm, without trailing zeros: 170, 172.5."""
    s = f"{v:.1f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def text_width(text: str, size: float, bold: bool = False) -> float:
    """Width (mm) of ``text`` in Helvetica (bold) of ``size`` mm (non-ASCII counts as '?')."""
    widths = _HELVETICA_BOLD if bold else _HELVETICA
    return sum(widths[(ord(c) if 32 <= ord(c) <= 126 else 63) - 32] for c in text) * size / 1000.0


def marker_rects(black: Sequence[Sequence[bool]], left: float, top: float, size: float) -> Tuple[Rect, ...]:
    """The black modules of a marker pattern (rows top to bottom, True = black) whose black square
    of side ``size`` has its top-left corner at (left, top), as one rectangle per horizontal run.
    Module edges are computed from the square's corner (no accumulated rounding)."""
    n = len(black)
    if n == 0 or any(len(row) != n for row in black):
        raise SheetError("a marker pattern must be a non-empty square grid")
    cell = size / n
    edge = lambda i: (left + i * cell) if i < n else left + size   # noqa: E731
    rects = []
    for r, row in enumerate(black):
        y0 = top + r * cell
        y1 = top + size if r == n - 1 else top + (r + 1) * cell
        c = 0
        while c < n:
            if row[c]:
                c0 = c
                while c < n and row[c]:
                    c += 1
                rects.append((edge(c0), y0, edge(c) - edge(c0), y1 - y0))
            else:
                c += 1
    return tuple(rects)


def _station_texts(station: Station, params: SheetParams, left_to_right) -> Dict[str, object]:
    s = station.marker_size * 1000.0
    centre = station.centre_marker
    order = ", ".join(str(m.id) for m in left_to_right)
    gaps = [(b.y - a.y) * 1000.0 for a, b in zip(left_to_right, left_to_right[1:])]
    if not gaps:
        spacing = "one marker"
    elif max(gaps) - min(gaps) < 0.05:
        spacing = f"centres {fmt_mm(gaps[0])} mm apart"
    else:
        spacing = "centre spacing " + ", ".join(f"{fmt_mm(g)}" for g in gaps) + " mm from left to right"
    heights = {round(m.z * 1000.0, 1) for m in station.markers}
    height_note = ("all centres at the same height" if len(heights) == 1
                   else "the other markers' centres at their heights relative to it")
    return {
        "title": f"Docking markers of station {station.name}",
        "note": "Print at 100 % / actual size (not 'fit to page'), then check the 100 mm line below.",
        "height": f"Centre of marker {centre.id}: {fmt_mm(centre.z * 1000.0)} mm above the floor",
        "lines": (
            f"Seen from the front (standing in front of the station): ids {order} from left to right.",
            f"Cut along the corner marks; glue the strip upright, with the centre of marker {centre.id} "
            f"(ticks) at that height; {height_note}.",
            f"Black squares {fmt_mm(s)} mm, {spacing}, white margin {fmt_mm(params.quiet_zone)} mm; "
            f"{station.dictionary} as generated by OpenCV.",
        ),
        "scale": f"{fmt_mm(params.scale_length)} mm",
        "scale_note": (f"Between the end ticks: {fmt_mm(params.scale_length)} mm; each black square: "
                       f"{fmt_mm(s)} mm both ways. Otherwise the print was scaled: print again."),
    }


# Font sizes (em, mm) and vertical steps of the layout.
_TITLE, _NOTE, _LABEL, _BODY, _FOOT = 5.0, 3.6, 4.2, 3.2, 2.5
_LEADING = 1.65


def layout_sheet(station: Station, patterns: Mapping[int, Sequence[Sequence[bool]]], page: str = "A4",
                 orientation: str = "auto", params: SheetParams = SheetParams(),
                 footer: str = "") -> SheetLayout:
    """Place ``station``'s markers (``patterns``: id -> black-module grid incl. the border, rows top
    to bottom) on the page as a viewer facing the station sees them. ``orientation``: auto
    (portrait when it fits, else landscape) | portrait | landscape. Raises SheetError when the
    sheet does not fit the page (the message names the page and the size needed)."""
    name, pw, ph = page_size(page)
    if orientation not in ("auto", "portrait", "landscape"):
        raise SheetError(f"orientation must be auto, portrait or landscape, got '{orientation}'")
    missing = [m.id for m in station.markers if m.id not in patterns]
    if missing:
        raise SheetError(f"no pattern for marker ids {missing}")
    p = params
    s = station.marker_size * 1000.0
    centre = station.centre_marker
    # Viewer's right = station +y; page y down = station -z. Relative to the centre marker.
    left_to_right = sorted(station.markers, key=lambda m: m.y)
    rel = {m.id: ((m.y - centre.y) * 1000.0, -(m.z - centre.z) * 1000.0) for m in station.markers}
    half = s / 2.0 + p.quiet_zone
    sx0 = min(u for u, _ in rel.values()) - half
    sx1 = max(u for u, _ in rel.values()) + half
    sy0 = min(v for _, v in rel.values()) - half
    sy1 = max(v for _, v in rel.values()) + half
    strip_w, strip_h = sx1 - sx0, sy1 - sy0
    ext = p.cut_gap + max(p.cut_length, p.tick_length)     # marks around the strip
    texts = _station_texts(station, p, left_to_right)

    # Vertical stack, relative to the top of the content (mm).
    y_title = CAP_HEIGHT * _TITLE
    y_note = y_title + _NOTE * _LEADING
    y_label = y_note + 7.0 + CAP_HEIGHT * _LABEL
    y_strip = y_label + 1.5 + ext
    y_height = y_strip + strip_h + ext + 3.5 + CAP_HEIGHT * _LABEL
    y_lines = [y_height + _BODY * _LEADING * (k + 1) + 0.8 for k in range(len(texts["lines"]))]
    y_scale = y_lines[-1] + 9.0
    y_scale_label = y_scale + 4.0 + CAP_HEIGHT * _NOTE
    y_scale_note = y_scale_label + _BODY * _LEADING
    y_footer = y_scale_note + 7.0
    need_h = y_footer + 1.0

    def widths(footer_text):
        return [strip_w + 2 * ext, p.scale_length + 6.0,
                text_width(texts["title"], _TITLE, True), text_width(texts["note"], _NOTE, True),
                text_width(texts["height"], _LABEL, True), text_width(texts["scale_note"], _BODY),
                text_width(footer_text, _FOOT)] + [text_width(t, _BODY) for t in texts["lines"]]

    options = {"auto": (("portrait", pw, ph), ("landscape", ph, pw)),
               "portrait": (("portrait", pw, ph),), "landscape": (("landscape", ph, pw),)}[orientation]
    chosen = None
    for orient, width, height in options:
        foot = f"leela_docking marker sheet: station {station.name}, page {name} {orient}" + (
            f", {footer}" if footer else "")
        need_w = max(widths(foot))
        if need_w <= width - 2 * p.printer_margin + 1e-9 and need_h <= height - 2 * p.printer_margin + 1e-9:
            chosen = (orient, width, height, foot, need_w)
            break
    if chosen is None:
        need_w = max(widths(f"leela_docking marker sheet: station {station.name}, page {name} landscape"))
        tried = " or ".join(o for o, _, _ in options)
        margin = 2 * p.printer_margin
        larger = [(page_size(k)[0], o) for k, (a, b) in sorted(PAGE_SIZES.items(), key=lambda e: e[1][0] * e[1][1])
                  for o, (a, b) in (("portrait", (a, b)), ("landscape", (b, a)))
                  if need_w <= a - margin and need_h <= b - margin]
        hint = ("choose another --page/--orientation (" + ", ".join(f"{n} {o}" for n, o in larger[:2])
                + (" fits)" if len(larger) == 1 else " fit)") if larger
                else "no standard page is large enough: give --page WIDTHxHEIGHT (mm)")
        desc = name if name.endswith(" mm") else f"{name} ({fmt_mm(pw)} x {fmt_mm(ph)} mm)"
        raise SheetError(
            f"station {station.name}: the marker strip ({len(station.markers)} markers of {fmt_mm(s)} mm) is "
            f"{fmt_mm(strip_w)} x {fmt_mm(strip_h)} mm; the sheet needs {fmt_mm(need_w)} x {fmt_mm(need_h)} mm "
            f"inside {fmt_mm(p.printer_margin)} mm printer margins and does not fit page {desc} "
            f"in {tried}: {hint}")
    orient, width, height, foot, need_w = chosen

    # Centre the content on the page; the strip centred horizontally, text left-aligned with the
    # wider of the strip (with its marks) and the text block.
    top = max(p.printer_margin, (height - need_h) / 2.0)
    mid = width / 2.0
    text_x = mid - need_w / 2.0 + (ext if need_w <= strip_w + 2 * ext + 1e-9 else 0.0)
    ox = mid - (sx0 + sx1) / 2.0          # page x of the centre marker's centre
    oy = top + y_strip - sy0              # page y of the centre marker's centre
    x0, x1, y0, y1 = ox + sx0, ox + sx1, oy + sy0, oy + sy1

    shapes: List[Shape] = []
    placed = []
    for m in left_to_right:
        cx, cy = ox + rel[m.id][0], oy + rel[m.id][1]
        grid = patterns[m.id]
        shapes.append(Shape(marker_rects(grid, cx - s / 2.0, cy - s / 2.0, s), 0.0, "marker"))
        placed.append(PlacedMarker(m.id, cx, cy, s, len(grid)))

    lw, g = p.line_width, p.cut_gap
    hline = lambda xa, xb, y: (min(xa, xb), y - lw / 2.0, abs(xb - xa), lw)   # noqa: E731
    vline = lambda x, ya, yb: (x - lw / 2.0, min(ya, yb), lw, abs(yb - ya))   # noqa: E731
    cuts = []
    for x, sgn_x in ((x0, -1.0), (x1, 1.0)):
        for y, sgn_y in ((y0, -1.0), (y1, 1.0)):
            cuts.append(hline(x + sgn_x * g, x + sgn_x * (g + p.cut_length), y))
            cuts.append(vline(x, y + sgn_y * g, y + sgn_y * (g + p.cut_length)))
    shapes.append(Shape(tuple(cuts), 0.0, "cut"))
    ticks = []
    for pm in placed:
        ticks.append(vline(pm.x, y0 - g, y0 - g - p.tick_length))
        ticks.append(vline(pm.x, y1 + g, y1 + g + p.tick_length))
    ticks.append(hline(x0 - g, x0 - g - p.tick_length, oy))
    ticks.append(hline(x1 + g, x1 + g + p.tick_length, oy))
    shapes.append(Shape(tuple(ticks), 0.0, "tick"))

    # Scale line: the bar, end ticks 6 mm (their centres scale_length apart), 10 mm ticks 2.5 mm.
    L, sw = p.scale_length, p.scale_width
    lx = mid - L / 2.0
    ly = top + y_scale
    scale = [(lx - sw / 2.0, ly - sw / 2.0, L + sw, sw),
             (lx - sw / 2.0, ly - 3.0, sw, 6.0), (lx + L - sw / 2.0, ly - 3.0, sw, 6.0)]
    k = 1
    while k * 10.0 < L - 1e-9:
        tall = 3.5 if abs(k * 10.0 - L / 2.0) < 1e-9 else 2.5
        scale.append((lx + k * 10.0 - sw / 2.0, ly - tall, sw, tall))
        k += 1
    shapes.append(Shape(tuple(scale), 0.0, "scale"))

    out: List[Text] = [
        Text(text_x, top + y_title, _TITLE, texts["title"], bold=True),
        Text(text_x, top + y_note, _NOTE, texts["note"], bold=True),
        Text(text_x, top + y_height, _LABEL, texts["height"], bold=True),
    ]
    out += [Text(text_x, top + y, _BODY, t) for y, t in zip(y_lines, texts["lines"])]
    for pm in placed:
        label = f"id {pm.id}" + (" (centre)" if pm.id == centre.id else "")
        out.append(Text(pm.x, top + y_label, _LABEL, label, "centre", True))
    out.append(Text(mid, top + y_scale_label, _NOTE, texts["scale"], "centre", True))
    out.append(Text(mid, top + y_scale_note, _BODY, texts["scale_note"], "centre"))
    out.append(Text(text_x, top + y_footer, _FOOT, foot, gray=0.4))
    return SheetLayout(station.name, name, orient, width, height, tuple(placed),
                       (x0, y0, x1 - x0, y1 - y0), (lx, ly, L), tuple(shapes), tuple(out))


# --------------------------------------------------------------------------------------------
# PDF (one vector page, written directly)
# --------------------------------------------------------------------------------------------

def _num(v: float) -> str:
    s = f"{v:.4f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def _pdf_string(text: str) -> str:
    text = "".join(c if 32 <= ord(c) <= 126 else "?" for c in text)
    return "(" + text.replace("\\", "\\\\").replace("(", "\\(").replace(")", "\\)") + ")"


def pdf_content(layout: SheetLayout) -> str:
    """The page's content stream: each shape one ``re ... f`` path, then the text (PDF points,
    origin bottom-left)."""
    H = layout.height
    ops = []
    for shape in layout.shapes:
        ops.append(f"{_num(shape.gray)} g")
        for x, y, w, h in shape.rects:
            ops.append(f"{_num(x * PT_PER_MM)} {_num((H - y - h) * PT_PER_MM)} "
                       f"{_num(w * PT_PER_MM)} {_num(h * PT_PER_MM)} re")
        ops.append("f")
    for t in layout.texts:
        w = text_width(t.text, t.size, t.bold)
        x = t.x - {"left": 0.0, "centre": w / 2.0, "right": w}[t.align]
        ops.append(f"{_num(t.gray)} g BT /{'F2' if t.bold else 'F1'} {_num(t.size * PT_PER_MM)} Tf "
                   f"{_num(x * PT_PER_MM)} {_num((H - t.y) * PT_PER_MM)} Td {_pdf_string(t.text)} Tj ET")
    return "\n".join(ops) + "\n"


def pdf_bytes(layout: SheetLayout) -> bytes:
    """A one-page PDF 1.4 file of ``layout`` (deterministic: no dates)."""
    content = pdf_content(layout).encode("latin-1")
    w, h = _num(layout.width * PT_PER_MM), _num(layout.height * PT_PER_MM)
    title = _pdf_string(f"Docking markers of station {layout.station}")
    objects = [
        "<< /Type /Catalog /Pages 2 0 R /ViewerPreferences << /PrintScaling /None >> >>",
        "<< /Type /Pages /Kids [3 0 R] /Count 1 >>",
        f"<< /Type /Page /Parent 2 0 R /MediaBox [0 0 {w} {h}] "
        "/Resources << /Font << /F1 5 0 R /F2 6 0 R >> >> /Contents 4 0 R >>",
        None,   # the content stream
        "<< /Type /Font /Subtype /Type1 /BaseFont /Helvetica /Encoding /WinAnsiEncoding >>",
        "<< /Type /Font /Subtype /Type1 /BaseFont /Helvetica-Bold /Encoding /WinAnsiEncoding >>",
        f"<< /Title {title} /Creator (leela_docking marker_sheet) >>",
    ]
    out = bytearray(b"%PDF-1.4\n%\xe2\xe3\xcf\xd3\n")
    offsets = []
    for i, obj in enumerate(objects, start=1):
        offsets.append(len(out))
        if obj is None:
            body = f"<< /Length {len(content)} >>\nstream\n".encode("latin-1") + content + b"endstream"
        else:
            body = obj.encode("latin-1")
        out += f"{i} 0 obj\n".encode("latin-1") + body + b"\nendobj\n"
    xref = len(out)
    out += f"xref\n0 {len(objects) + 1}\n0000000000 65535 f \n".encode("latin-1")
    for off in offsets:
        out += f"{off:010d} 00000 n \n".encode("latin-1")
    out += (f"trailer\n<< /Size {len(objects) + 1} /Root 1 0 R /Info {len(objects)} 0 R >>\n"
            f"startxref\n{xref}\n%%EOF\n").encode("latin-1")
    return bytes(out)


# --------------------------------------------------------------------------------------------
# PNG (the same page rasterised; numpy, text via matplotlib's FreeType or OpenCV)
# --------------------------------------------------------------------------------------------

def _coverage(a: float, b: float, n: int):
    """Pixels (edges at integers) covered by [a, b): first index and the covered fractions."""
    import numpy as np
    i0, i1 = max(0, int(math.floor(a))), min(n, int(math.ceil(b)))
    if i1 <= i0:
        return i0, np.zeros(0)
    idx = np.arange(i0, i1, dtype=np.float64)
    return i0, np.clip(np.minimum(b, idx + 1.0) - np.maximum(a, idx), 0.0, 1.0)


def raster_size(layout: SheetLayout, dpi: float) -> Tuple[int, int]:
    """(width, height) px of the page at ``dpi``."""
    k = dpi / MM_PER_INCH
    return int(round(layout.width * k)), int(round(layout.height * k))


def rasterise(layout: SheetLayout, dpi: float = 600.0, font: str = "auto"):
    """The page as an 8-bit grey image (rows top to bottom) at ``dpi``: each shape by the exact
    area coverage of its rectangles (pixel edges at integer coordinates), then the text
    (``font``: auto = matplotlib's FreeType when installed, else hershey = OpenCV's)."""
    import numpy as np
    k = dpi / MM_PER_INCH
    width, height = raster_size(layout, dpi)
    page = np.full((height, width), 255, np.uint8)
    for shape in layout.shapes:
        if not shape.rects:
            continue
        bx0 = max(0, int(math.floor(min(r[0] for r in shape.rects) * k)))
        by0 = max(0, int(math.floor(min(r[1] for r in shape.rects) * k)))
        bx1 = min(width, int(math.ceil(max(r[0] + r[2] for r in shape.rects) * k)))
        by1 = min(height, int(math.ceil(max(r[1] + r[3] for r in shape.rects) * k)))
        if bx1 <= bx0 or by1 <= by0:
            continue
        ink = np.zeros((by1 - by0, bx1 - bx0))
        for x, y, w, h in shape.rects:
            c0, cx = _coverage(x * k, (x + w) * k, width)
            r0, cy = _coverage(y * k, (y + h) * k, height)
            if cx.size and cy.size:
                ink[r0 - by0:r0 - by0 + cy.size, c0 - bx0:c0 - bx0 + cx.size] += np.outer(cy, cx)
        value = 255.0 * (1.0 - np.clip(ink, 0.0, 1.0) * (1.0 - shape.gray))
        region = page[by0:by1, bx0:bx1]
        np.minimum(region, np.round(value).astype(np.uint8), out=region)
    _TextRenderer(font != "hershey", k, dpi).draw_all(page, layout.texts)
    return page


# Fonts with Helvetica's metrics first (so the PNG's lines are as long as the PDF's), then the
# DejaVu Sans that ships with matplotlib.
_PNG_FONT_FAMILIES = ("Liberation Sans", "Nimbus Sans", "Nimbus Sans L", "Arimo", "Helvetica", "Arial")


def _font_files() -> Tuple[str, str]:
    """(regular, bold) font files for the PNG's text."""
    from matplotlib import font_manager
    for family in _PNG_FONT_FAMILIES:
        try:
            return tuple(font_manager.findfont(font_manager.FontProperties(family=family, weight=w),
                                               fallback_to_default=False) for w in ("normal", "bold"))
        except ValueError:
            continue
    return tuple(font_manager.findfont(font_manager.FontProperties(family="DejaVu Sans", weight=w))
                 for w in ("normal", "bold"))


class _TextRenderer:
    """Draws the layout's text into the page: matplotlib's FreeType (``freetype`` and matplotlib
    installed) or else OpenCV's Hershey font. Lines of one style (size, bold) share one scale
    factor, at most 1, that keeps every one of them within its Helvetica width in the PDF."""

    def __init__(self, freetype: bool, px_per_mm: float, dpi: float):
        self.k, self.dpi = px_per_mm, dpi
        self.fonts = None
        if freetype:
            try:
                from matplotlib import ft2font
                regular, bold = _font_files()
                self.fonts = {False: ft2font.FT2Font(regular), True: ft2font.FT2Font(bold)}
            except Exception:   # noqa: BLE001 - any problem with matplotlib: OpenCV's font
                self.fonts = None

    def draw_all(self, page, texts: Sequence[Text]) -> None:
        scale: Dict[Tuple[float, bool], float] = {}
        for t in texts:
            target = text_width(t.text, t.size, t.bold) * self.k
            width = self._render(t, 1.0)[1]
            if width > 0 and target > 0:
                key = (t.size, t.bold)
                scale[key] = min(scale.get(key, 1.0), target / width)
        for t in texts:
            alpha, width, left, top = self._render(t, scale.get((t.size, t.bold), 1.0))
            x = t.x * self.k - {"left": 0.0, "centre": width / 2.0, "right": width}[t.align]
            self._paste(page, alpha, int(round(x + left)), int(round(t.y * self.k + top)), t.gray)

    def _render(self, t: Text, scale: float):
        """(alpha bitmap, advance width px, bitmap left and top offsets from the pen position at
        the baseline, px)."""
        import numpy as np
        if self.fonts is not None:
            font = self.fonts[t.bold]
            font.set_size(t.size * PT_PER_MM * scale, self.dpi)
            font.set_text(t.text, 0.0)
            font.draw_glyphs_to_bitmap(antialiased=True)
            alpha = np.asarray(font.get_image())
            xo = font.get_bitmap_offset()[0] / 64.0
            # As matplotlib's Agg backend: the bitmap's bottom row lies `descent` below the baseline.
            top = font.get_descent() / 64.0 + 1.0 - alpha.shape[0]
            return alpha, font.get_width_height()[0] / 64.0, xo, top
        import cv2
        face = cv2.FONT_HERSHEY_DUPLEX
        cap = CAP_HEIGHT * t.size * self.k * scale
        thickness = max(1, int(round(cap / (12.0 if t.bold else 20.0))))
        size = cap / cv2.getTextSize("H", face, 1.0, thickness)[0][1]
        (w, h), base = cv2.getTextSize(t.text, face, size, thickness)
        pad = thickness + 2
        alpha = np.zeros((h + base + 2 * pad, w + 2 * pad), np.uint8)
        cv2.putText(alpha, t.text, (pad, pad + h), face, size, 255, thickness, cv2.LINE_AA)
        return alpha, float(w), -float(pad), -float(h + pad)

    @staticmethod
    def _paste(page, alpha, left: int, top: int, gray: float) -> None:
        import numpy as np
        h, w = alpha.shape
        x0, y0 = max(0, left), max(0, top)
        x1, y1 = min(page.shape[1], left + w), min(page.shape[0], top + h)
        if x1 <= x0 or y1 <= y0:
            return
        a = alpha[y0 - top:y1 - top, x0 - left:x1 - left].astype(np.float64) / 255.0
        value = np.round(255.0 * (1.0 - a * (1.0 - gray))).astype(np.uint8)
        region = page[y0:y1, x0:x1]
        np.minimum(region, value, out=region)


def png_bytes(gray, dpi: float) -> bytes:
    """An 8-bit greyscale PNG of ``gray`` (2-D uint8) with ``dpi`` in its pHYs chunk (as pixels
    per metre, the PNG unit: 600 dpi -> 23622 px/m)."""
    import numpy as np
    img = np.ascontiguousarray(gray, dtype=np.uint8)
    if img.ndim != 2 or img.size == 0:
        raise SheetError("png_bytes needs a non-empty 2-D grey image")
    h, w = img.shape
    rows = np.empty((h, w + 1), np.uint8)
    rows[:, 0] = 2                                 # filter "Up": each row minus the one above
    rows[0, 1:] = img[0]
    rows[1:, 1:] = img[1:] - img[:-1]              # uint8 arithmetic wraps modulo 256, as PNG wants

    def chunk(tag: bytes, data: bytes) -> bytes:
        return (struct.pack(">I", len(data)) + tag + data
                + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF))

    ppm = int(round(dpi / (MM_PER_INCH / 1000.0)))
    return (b"\x89PNG\r\n\x1a\n"
            + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0))
            + chunk(b"pHYs", struct.pack(">IIB", ppm, ppm, 1))
            + chunk(b"tEXt", b"Software\x00leela_docking marker_sheet")
            + chunk(b"IDAT", zlib.compress(rows.tobytes(), 6))
            + chunk(b"IEND", b""))


def png_dpi(data: bytes) -> Optional[float]:
    """The DPI stored in a PNG's pHYs chunk (None without one, or when its unit is not metres)."""
    pos = 8
    while pos + 8 <= len(data):
        length, tag = struct.unpack(">I4s", data[pos:pos + 8])
        if tag == b"pHYs":
            x, _y, unit = struct.unpack(">IIB", data[pos + 8:pos + 17])
            return x * MM_PER_INCH / 1000.0 if unit == 1 else None
        if tag == b"IDAT":
            return None
        pos += 12 + length
    return None


# --------------------------------------------------------------------------------------------
# Marker patterns (OpenCV) and the whole sheet
# --------------------------------------------------------------------------------------------

def marker_pattern(dictionary: str, marker_id: int, border_bits: int = 1) -> List[List[bool]]:
    """The black modules (rows top to bottom, True = black) of ``marker_id`` in the cv2.aruco
    predefined ``dictionary``, border included, from ``cv2.aruco.generateImageMarker``."""
    import cv2
    if not dictionary.startswith("DICT_") or not hasattr(cv2.aruco, dictionary):
        raise SheetError(f"unknown cv2.aruco dictionary '{dictionary}'")
    d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, dictionary))
    count = d.bytesList.shape[0]
    if not 0 <= marker_id < count:
        raise SheetError(f"marker id {marker_id} is not in {dictionary} (ids 0..{count - 1})")
    cells = d.markerSize + 2 * border_bits
    img = cv2.aruco.generateImageMarker(d, int(marker_id), cells, borderBits=border_bits)
    return [[bool(v < 128) for v in row] for row in img]


def station_layout(station: Station, page: str = "A4", orientation: str = "auto",
                   params: SheetParams = SheetParams(), footer: str = "") -> SheetLayout:
    """``layout_sheet`` with the station's own dictionary's patterns (needs OpenCV)."""
    patterns = {m.id: marker_pattern(station.dictionary, m.id, params.border_bits) for m in station.markers}
    return layout_sheet(station, patterns, page, orientation, params, footer)


def sheet_basename(station_name: str) -> str:
    return "marker_sheet_" + re.sub(r"[^A-Za-z0-9_.-]", "_", station_name)


def write_sheet(station: Station, out_dir: str, page: str = "A4", orientation: str = "auto",
                dpi: float = 600.0, formats: Sequence[str] = ("pdf", "png"),
                params: SheetParams = SheetParams(), source: str = "") -> List[str]:
    """Write ``marker_sheet_<station>.pdf`` / ``.png`` into ``out_dir``; returns their paths."""
    footer = ", ".join(x for x in (f"from {source}" if source else "",
                                   f"PNG {fmt_mm(dpi)} dpi" if "png" in formats else "") if x)
    layout = station_layout(station, page, orientation, params, footer)
    os.makedirs(out_dir, exist_ok=True)
    base = os.path.join(out_dir, sheet_basename(station.name))
    paths = []
    if "pdf" in formats:
        with open(base + ".pdf", "wb") as f:
            f.write(pdf_bytes(layout))
        paths.append(base + ".pdf")
    if "png" in formats:
        with open(base + ".png", "wb") as f:
            f.write(png_bytes(rasterise(layout, dpi), dpi))
        paths.append(base + ".png")
    return paths


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python3 -m leela_docking.marker_sheet",
        description="Write a station's markers as PDF and PNG at exact physical size, for printing "
                    "at 100 % / actual size.")
    parser.add_argument("--station", action="append", default=None,
                        help="station name (repeatable; default: every station in the file)")
    parser.add_argument("--stations-file", default=DEFAULT_STATIONS_FILE,
                        help="station YAML (default: the repository's config/stations.yaml)")
    parser.add_argument("--page", default="A4", help="A3, A4, A5, Letter, Legal or WIDTHxHEIGHT in mm (default A4)")
    parser.add_argument("--orientation", default="auto", choices=("auto", "portrait", "landscape"),
                        help="auto: portrait when the sheet fits, else landscape (default)")
    parser.add_argument("--dpi", type=float, default=600.0, help="PNG resolution, stored in the PNG (default 600)")
    parser.add_argument("--quiet-zone", type=float, default=SheetParams.quiet_zone,
                        help="mm of white around each black square (default %(default)s)")
    parser.add_argument("--formats", default="pdf,png", help="comma-separated: pdf, png (default pdf,png)")
    parser.add_argument("--out-dir", default=".", help="output directory (default: the current one)")
    args = parser.parse_args(argv)
    formats = tuple(f.strip().lower() for f in args.formats.split(",") if f.strip())
    bad = [f for f in formats if f not in ("pdf", "png")]
    if bad or not formats:
        parser.error(f"--formats: expected pdf and/or png, got '{args.formats}'")
    if not 10.0 <= args.dpi <= 2400.0:
        parser.error(f"--dpi must be in [10, 2400], got {args.dpi:g}")
    if args.quiet_zone < 0:
        parser.error("--quiet-zone must be >= 0")
    try:
        db = StationDatabase.from_yaml_file(args.stations_file)
        stations = [db.get(n) for n in args.station] if args.station else list(db)
        source = os.path.relpath(args.stations_file) if not os.path.relpath(
            args.stations_file).startswith("..") else args.stations_file
        params = SheetParams(quiet_zone=args.quiet_zone)
        for station in stations:
            paths = write_sheet(station, args.out_dir, args.page, args.orientation, args.dpi, formats,
                                params, source)
            for path in paths:
                print(f"marker_sheet: wrote {path}")
        print("marker_sheet: print at 100 % / actual size (PNG: at its stored DPI) and check the "
              "100 mm line with a ruler")
        return 0
    except (SheetError, ConfigError, OSError) as e:
        print(f"marker_sheet: error: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
