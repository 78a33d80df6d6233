"""A printable sheet of a station's markers, as PDF and PNG at exact physical size (SPEC 6).

From the station YAML: the station's markers as they sit on its face seen from the front (a
viewer facing the station: station +y is on the viewer's RIGHT, z up), each the black square of
``marker_size`` with a white quiet zone, at their configured centre spacing and relative heights;
their ids above them; corner cut marks around the strip of markers; ticks at the marker centres
and at the centre marker's height; a 100 mm scale-check line; the centre marker's height above the
floor, and the note to print at 100 %.

    python3 -m leela_docking.tools.marker_sheet [--station room301] [--stations-file config/stations.yaml]
        [--page A4] [--orientation auto] [--dpi 600] [--out-dir DIR] [--formats pdf,png]

Layout (``layout_sheet``) is pure geometry in millimetres on the page (origin top-left, x right,
y down) and needs neither ROS nor OpenCV (text widths come from matplotlib's font metrics); the
marker patterns come from ``cv2.aruco.generateImageMarker`` (``marker_pattern``), i.e. the images
the detector expects with ``official_apriltag_images: false``. Matplotlib draws both files from one
figure the size of the page whose axes spans it in page millimetres (``pdf_bytes``, ``png_bytes``):
each marker one filled path of its black modules (exact mm, no seams), text in DejaVu Sans (shipped
with matplotlib, so every machine sets the same widths), the PDF page exactly the page with the
text embedded as TrueType, the PNG at the requested DPI, stored in its pHYs chunk (printing at
that DPI gives the true size).

A sheet that does not fit the page in either orientation is an error naming the page (no tiling:
one sheet keeps the markers' relative placement exact).
"""
from __future__ import annotations

import argparse
import io
import os
import re
import sys
from dataclasses import dataclass
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

import matplotlib
import matplotlib.style
from matplotlib import font_manager
from matplotlib.figure import Figure
from matplotlib.patches import PathPatch
from matplotlib.path import Path
from matplotlib.textpath import text_to_path

from ..core.config import package_file
from ..core.errors import ConfigError
from ..core.station import Station, StationDatabase

MM_PER_INCH = 25.4
PT_PER_MM = 72.0 / MM_PER_INCH

# Portrait width x height, mm.
PAGE_SIZES = {"A3": (297.0, 420.0), "A4": (210.0, 297.0), "A5": (148.0, 210.0),
              "LETTER": (215.9, 279.4), "LEGAL": (215.9, 355.6)}

DEFAULT_STATIONS_FILE = package_file("config", "stations.yaml")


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
    align: str = "left"     # left | centre (about x)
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


def _font(bold: bool, size: float) -> font_manager.FontProperties:
    """matplotlib's own DejaVu Sans (bold) of ``size`` (points, or any unit text_width reads)."""
    name = "DejaVuSans-Bold.ttf" if bold else "DejaVuSans.ttf"
    return font_manager.FontProperties(fname=os.path.join(matplotlib.get_data_path(), "fonts", "ttf", name),
                                       size=size)


def text_width(text: str, size: float, bold: bool = False) -> float:
    """Advance width (mm) of ``text`` in the sheet's font, (bold) DejaVu Sans of em ``size`` mm,
    unhinted (as both files set it)."""
    return text_to_path.get_text_width_height_descent(text, _font(bold, size), ismath=False)[0]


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


# Font sizes (em, mm; DejaVu Sans, its lines no longer than Helvetica's of 5, 3.6, 4.2, 3.2, 2.5 mm
# so the same stations fit the same pages) and vertical steps of the layout.
_TITLE, _NOTE, _LABEL, _BODY, _FOOT = 4.1, 2.95, 3.45, 2.75, 2.2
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

    # Vertical stack, relative to the top of the content (mm); cap: the font's cap height, em.
    cap = text_to_path.get_text_width_height_descent("H", _font(False, 1.0), ismath=False)[1]
    y_title = cap * _TITLE
    y_note = y_title + _NOTE * _LEADING
    y_label = y_note + 7.0 + cap * _LABEL
    y_strip = y_label + 1.5 + ext
    y_height = y_strip + strip_h + ext + 3.5 + cap * _LABEL
    y_lines = [y_height + _BODY * _LEADING * (k + 1) + 0.8 for k in range(len(texts["lines"]))]
    y_scale = y_lines[-1] + 9.0
    y_scale_label = y_scale + 4.0 + cap * _NOTE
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
# PDF and PNG, both drawn by matplotlib at exact physical scale
# --------------------------------------------------------------------------------------------

# Matplotlib's defaults whatever the user's matplotlibrc says (e.g. a tight bbox would crop the
# page), then: text embedded as TrueType (vector glyphs that stay selectable text), unhinted glyph
# advances as text_width measures them (hinting moves 600 dpi lines' ends by up to 2 mm), and
# rectangle edges where the layout puts them, not snapped to the pixel grid.
_STYLE = ("default", {"pdf.fonttype": 42, "text.hinting": "no_hinting", "path.snap": False})
_ALIGN = {"left": "left", "centre": "center"}
# Figure pixels added above a whole number: matplotlib truncates the canvas to whole pixels, and
# n / dpi * dpi can come out just below n.
_PX_PAD = 1e-6


def _figure(layout: SheetLayout, width: float, height: float) -> Figure:
    """A ``width`` x ``height`` mm figure (at least the page) whose single axes spans it in page
    mm (origin top-left, y down, aspect equal): 1 mm of data is 1 mm on paper."""
    fig = Figure(figsize=(width / MM_PER_INCH, height / MM_PER_INCH), facecolor="white")
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    ax.set_axis_off()
    ax.set_xlim(0.0, width)
    ax.set_ylim(height, 0.0)
    ax.set_aspect("equal")
    for shape in layout.shapes:
        # One path per shape: abutting modules are filled together, without seams.
        verts = [v for x, y, w, h in shape.rects
                 for v in ((x, y), (x + w, y), (x + w, y + h), (x, y + h), (x, y))]
        codes = [Path.MOVETO, Path.LINETO, Path.LINETO, Path.LINETO, Path.CLOSEPOLY] * len(shape.rects)
        ax.add_patch(PathPatch(Path(verts, codes), facecolor=(shape.gray,) * 3, edgecolor="none",
                               linewidth=0.0))
    for t in layout.texts:
        ax.text(t.x, t.y, t.text, fontproperties=_font(t.bold, t.size * PT_PER_MM), ha=_ALIGN[t.align],
                va="baseline", color=(t.gray,) * 3, parse_math=False)
    return fig


def pdf_bytes(layout: SheetLayout) -> bytes:
    """A one-page PDF of ``layout``: the page exactly (A4: 595.28 x 841.89 pt), vector paths and
    embedded TrueType text (deterministic: no dates)."""
    out = io.BytesIO()
    with matplotlib.style.context(_STYLE):
        _figure(layout, layout.width, layout.height).savefig(
            out, format="pdf", metadata={"Title": f"Docking markers of station {layout.station}",
                                         "Creator": "leela_docking marker_sheet", "CreationDate": None})
    return out.getvalue()


def png_bytes(layout: SheetLayout, dpi: float) -> bytes:
    """A PNG of ``layout`` at ``dpi`` (stored in its pHYs chunk): the page rounded to whole
    pixels (A4 at 600 dpi: 4961 x 7016 px), page mm (0, 0) at the top-left pixel's corner and
    ``dpi`` / 25.4 px per mm."""
    k = dpi / MM_PER_INCH
    width, height = ((round(v * k) + _PX_PAD) / k for v in (layout.width, layout.height))
    out = io.BytesIO()
    with matplotlib.style.context(_STYLE):
        _figure(layout, width, height).savefig(out, format="png", dpi=dpi,
                                               metadata={"Software": "leela_docking marker_sheet"})
    return out.getvalue()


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
            f.write(png_bytes(layout, dpi))
        paths.append(base + ".png")
    return paths


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python3 -m leela_docking.tools.marker_sheet",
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
