"""The printable marker sheet: layout geometry, the PDF and PNG files read back (the PDF's page
size, paths and text; the PNG's DPI and pixels), and their physical size measured in rendered
pages (pdftoppm for the PDF, when installed) with the markers detected by
cv2.aruco.ArucoDetector in the station's dictionary."""
import copy
import io
import os
import re
import shutil
import subprocess
import zlib

import matplotlib
import numpy as np
import pytest
import yaml
from PIL import Image

from leela_docking.tools import marker_sheet as ms
from leela_docking.core.station import StationDatabase

CONFIG = os.path.join(os.path.dirname(__file__), "..", "..", "config", "stations.yaml")
MM = 25.4            # mm per inch


def room301():
    return StationDatabase.from_yaml_file(CONFIG).get("room301")


def station_with(edit):
    with open(CONFIG) as f:
        data = yaml.safe_load(f)
    data = copy.deepcopy(data)
    edit(data["stations"][0])
    return StationDatabase.from_dict(data).stations[0]


def fake_patterns(station, n=8):
    """Border black, a chequered interior: enough for the pure layout tests (no OpenCV)."""
    grid = [[r in (0, n - 1) or c in (0, n - 1) or (r + c) % 2 == 0 for c in range(n)] for r in range(n)]
    return {m.id: grid for m in station.markers}


# --------------------------------------------------------------------------------------------
# Layout (pure)
# --------------------------------------------------------------------------------------------

def test_markers_placed_as_a_viewer_facing_the_station_sees_them():
    station = room301()
    layout = ms.layout_sheet(station, fake_patterns(station), "A4")
    # 3 x 50 mm at 100 mm spacing + 10 mm quiet zones = 270 mm: only landscape fits A4.
    assert (layout.page, layout.orientation) == ("A4", "landscape")
    assert (layout.width, layout.height) == (297.0, 210.0)
    # Largest station y (id 0 at y = +0.10) on the viewer's right.
    assert [m.id for m in layout.markers] == [2, 1, 0]
    xs = [m.x for m in layout.markers]
    assert np.diff(xs) == pytest.approx([100.0, 100.0], abs=1e-9)
    assert all(m.size == pytest.approx(50.0) and m.y == pytest.approx(layout.markers[1].y) for m in layout.markers)
    x, y, w, h = layout.strip
    assert (w, h) == pytest.approx((270.0, 70.0))
    assert x + w / 2.0 == pytest.approx(297.0 / 2.0)


def test_marker_modules_cover_exactly_the_black_square():
    station = room301()
    layout = ms.layout_sheet(station, fake_patterns(station), "A4")
    markers = [s for s in layout.shapes if s.kind == "marker"]
    assert len(markers) == 3
    for shape, m in zip(markers, layout.markers):
        xs0 = min(r[0] for r in shape.rects)
        xs1 = max(r[0] + r[2] for r in shape.rects)
        ys0 = min(r[1] for r in shape.rects)
        ys1 = max(r[1] + r[3] for r in shape.rects)
        assert (xs0, ys0, xs1, ys1) == pytest.approx((m.x - 25, m.y - 25, m.x + 25, m.y + 25), abs=1e-9)
        # Area of the black modules = number of black cells x (50 / 8)^2 (runs do not overlap).
        black = sum(sum(row) for row in fake_patterns(station)[m.id])
        assert sum(r[2] * r[3] for r in shape.rects) == pytest.approx(black * (50.0 / 8) ** 2)


def test_relative_heights_follow_z_and_everything_stays_inside_the_printer_margins():
    def edit(s):
        s["markers"][0]["z"] = 0.19        # id 0 (right) 20 mm higher
        s["markers"][2]["z"] = 0.16        # id 2 (left) 10 mm lower
    station = station_with(edit)
    layout = ms.layout_sheet(station, fake_patterns(station), "A4")
    by_id = {m.id: m for m in layout.markers}
    assert by_id[1].y - by_id[0].y == pytest.approx(20.0)
    assert by_id[2].y - by_id[1].y == pytest.approx(10.0)
    assert layout.strip[3] == pytest.approx(50 + 20 + 30)
    margin = ms.SheetParams().printer_margin
    for shape in layout.shapes:
        for x, y, w, h in shape.rects:
            assert margin <= x and x + w <= layout.width - margin
            assert margin <= y and y + h <= layout.height - margin
    for t in layout.texts:
        w = ms.text_width(t.text, t.size, t.bold)
        left = t.x - {"left": 0, "centre": w / 2, "right": w}[t.align]
        assert margin <= left and left + w <= layout.width - margin
    texts = [t.text for t in layout.texts]
    assert "Centre of marker 1: 170 mm above the floor" in texts


def test_sheet_texts_name_ids_height_and_the_print_note():
    station = room301()
    layout = ms.layout_sheet(station, fake_patterns(station), "A4")
    texts = [t.text for t in layout.texts]
    assert "Centre of marker 1: 170 mm above the floor" in texts
    assert any("100 %" in t and "actual size" in t for t in texts)
    assert any("ids 2, 1, 0 from left to right" in t for t in texts)
    assert any("DICT_APRILTAG_36h11" in t for t in texts)
    labels = {t.text: t.x for t in layout.texts if t.text.startswith("id ")}
    assert labels == pytest.approx({"id 2": layout.markers[0].x, "id 1 (centre)": layout.markers[1].x,
                                    "id 0": layout.markers[2].x})
    x0, y, length = layout.scale_line
    assert length == 100.0 and "100 mm" in texts


def test_too_small_page_is_an_error_naming_it():
    station = room301()
    with pytest.raises(ms.SheetError, match=r"A5 \(148 x 210 mm\).*A4 landscape"):
        ms.layout_sheet(station, fake_patterns(station), "A5")
    with pytest.raises(ms.SheetError, match=r"A4 \(210 x 297 mm\) in portrait"):
        ms.layout_sheet(station, fake_patterns(station), "A4", orientation="portrait")
    assert ms.layout_sheet(station, fake_patterns(station), "a3").orientation == "portrait"
    assert ms.layout_sheet(station, fake_patterns(station), "300x200").page == "300 x 200 mm"
    with pytest.raises(ms.SheetError, match="unknown page size"):
        ms.page_size("B7")


# --------------------------------------------------------------------------------------------
# PDF and PNG files (matplotlib), read back
# --------------------------------------------------------------------------------------------

def pdf_page(data):
    """The page of a PDF written by pdf_bytes: (MediaBox width, height in pt, the filled paths
    of its content outside text objects as [(grey, [subpath bbox (x0, y0, x1, y1) in mm from the
    top-left])] in drawing order)."""
    box = re.search(rb"/MediaBox \[ ?0 0 ([\d.]+) ([\d.]+) ?\]", data)
    width_pt, height_pt = float(box.group(1)), float(box.group(2))
    contents = re.search(rb"/Contents (\d+) 0 R", data).group(1)
    start = data.index(b"stream\n", data.index(b"\n" + contents + b" 0 obj")) + 7
    stream = zlib.decompressobj().decompress(data[start:]).decode("latin-1")
    stream = re.sub(r"\bBT\b.*?\bET\b", " ", stream, flags=re.S)
    paths, subpaths, points, nums, grey = [], [], [], [], None

    def close():
        if points:
            xs = [x / ms.PT_PER_MM for x, _ in points]
            ys = [(height_pt - y) / ms.PT_PER_MM for _, y in points]
            subpaths.append((min(xs), min(ys), max(xs), max(ys)))
            points.clear()
    for tok in stream.split():
        try:
            nums.append(float(tok))
            continue
        except ValueError:
            pass
        if tok == "m":
            close()
        if tok in ("m", "l"):
            points.append(tuple(nums[-2:]))
        elif tok == "re":
            x, y, w, h = nums[-4:]
            points.extend([(x, y), (x + w, y + h)])
            close()
        elif tok == "g":
            grey = nums[-1]
        elif tok in ("f", "f*", "n"):       # fill, or end a clipping path unpainted
            close()
            if tok != "n":
                paths.append((grey, list(subpaths)))
            subpaths.clear()
        nums = []
    return width_pt, height_pt, paths


def rect_box(rect):
    x, y, w, h = rect
    return (x, y, x + w, y + h)


def test_pdf_draws_every_rectangle_of_the_layout_exactly():
    station = room301()
    layout = ms.layout_sheet(station, fake_patterns(station), "A4")
    data = ms.pdf_bytes(layout)
    assert data.startswith(b"%PDF-") and data.rstrip().endswith(b"%%EOF")
    width_pt, height_pt, paths = pdf_page(data)
    assert (width_pt, height_pt) == pytest.approx((841.8898, 595.2756), abs=1e-4)      # A4 landscape
    # The white page, then each shape as one path of its rectangles, where the layout puts them.
    assert paths[0] == (1.0, [pytest.approx((0.0, 0.0, 297.0, 210.0), abs=1e-5)])
    assert len(paths) == 1 + len(layout.shapes)
    for (grey, boxes), shape in zip(paths[1:], layout.shapes):
        assert grey == shape.gray
        assert boxes == [pytest.approx(rect_box(r), abs=1e-5) for r in shape.rects]
    # The physical checks, read from the file: three 50 mm squares, centres 100 mm apart.
    squares = [(min(b[0] for b in boxes), min(b[1] for b in boxes), max(b[2] for b in boxes),
                max(b[3] for b in boxes)) for _, boxes in paths[1:4]]
    for (x0, y0, x1, y1), m in zip(squares, layout.markers):
        assert (x1 - x0, y1 - y0) == pytest.approx((50.0, 50.0), abs=1e-5)
        assert ((x0 + x1) / 2, (y0 + y1) / 2) == pytest.approx((m.x, m.y), abs=1e-5)
    assert np.diff([(x0 + x1) / 2 for x0, _, x1, _ in squares]) == pytest.approx([100.0, 100.0], abs=1e-5)


def small_station():
    """Two 30 mm markers 60 mm apart: fits every page size in portrait."""
    def edit(s):
        s["markers"] = [{"id": 0, "y": 0.03, "z": 0.17}, {"id": 1, "y": -0.03, "z": 0.17}]
        s["marker_size"] = 0.03
    return station_with(edit)


@pytest.mark.parametrize("page, orientation, size_pt", [
    ("A4", "portrait", (595.28, 841.89)), ("A4", "landscape", (841.89, 595.28)),
    ("A3", "portrait", (841.89, 1190.55)), ("Letter", "portrait", (612.0, 792.0)),
    ("200x150", "landscape", (566.93, 425.20)), ("A5", "landscape", (595.28, 419.53))])
def test_pdf_page_is_exactly_the_page(page, orientation, size_pt):
    station = small_station()
    layout = ms.layout_sheet(station, fake_patterns(station), page, orientation)
    assert layout.orientation == orientation
    width_pt, height_pt, _ = pdf_page(ms.pdf_bytes(layout))
    assert (width_pt, height_pt) == pytest.approx(size_pt, abs=0.005)
    assert (width_pt, height_pt) == pytest.approx((layout.width * ms.PT_PER_MM, layout.height * ms.PT_PER_MM),
                                                  abs=1e-6)


def test_pdf_text_is_embedded_vector_text(tmp_path):
    station = room301()
    layout = ms.layout_sheet(station, fake_patterns(station), "A4")
    data = ms.pdf_bytes(layout)
    # TrueType glyph outlines embedded (no bitmap fonts, no images), the same font for everyone.
    assert b"/FontFile2" in data and b"DejaVuSans" in data
    assert b"/Type3" not in data and b"/Subtype /Image" not in data
    assert b"Docking markers of station room301" in data        # the Info title
    if shutil.which("pdftotext") is None:
        pytest.skip("pdftotext (poppler-utils) not installed: text content not extracted")
    pdf = tmp_path / "sheet.pdf"
    pdf.write_bytes(data)
    text = subprocess.run(["pdftotext", str(pdf), "-"], check=True, capture_output=True, text=True,
                          timeout=60).stdout
    for t in layout.texts:
        assert t.text in text


def png_gray(data):
    """A PNG's pixels as 8-bit grey (rows top to bottom)."""
    return np.asarray(Image.open(io.BytesIO(data)).convert("L"))


def png_dpi(data):
    """The DPI in a PNG's pHYs chunk, as Pillow reads it."""
    x, y = Image.open(io.BytesIO(data)).info["dpi"]
    assert x == y
    return x


# At 33 dpi both sides of A4 in pixels, n / dpi * dpi, come out just below n.
@pytest.mark.parametrize("dpi", [100.0, 300.0, 254.0, 33.0])
def test_png_has_its_dpi_and_the_page_in_whole_pixels(dpi):
    station = room301()
    layout = ms.layout_sheet(station, fake_patterns(station), "A4")
    data = ms.png_bytes(layout, dpi)
    assert png_dpi(data) == pytest.approx(dpi, abs=0.01)
    assert Image.open(io.BytesIO(data)).size == (round(297 / MM * dpi), round(210 / MM * dpi))


def test_png_rectangles_have_their_exact_area_and_place():
    station = room301()
    layout = ms.layout_sheet(station, fake_patterns(station), "A4")
    dpi = 150.0
    k = dpi / MM
    page = png_gray(ms.png_bytes(layout, dpi))
    assert page.shape == (round(210 / MM * dpi), round(297 / MM * dpi))
    for shape, m in zip([s for s in layout.shapes if s.kind == "marker"], layout.markers):
        x0, x1 = int((m.x - 26) * k), int((m.x + 26) * k)
        y0, y1 = int((m.y - 26) * k), int((m.y + 26) * k)
        ink = (255.0 - page[y0:y1, x0:x1]) / 255.0
        area = sum(w * h for _, _, w, h in shape.rects)
        assert ink.sum() / k ** 2 == pytest.approx(area, rel=1e-3)                  # mm^2
        # The ink's centroid is the modules' (the page is neither shifted nor scaled): mm.
        cx = sum((x + w / 2) * w * h for x, _, w, h in shape.rects) / area
        cy = sum((y + h / 2) * w * h for _, y, w, h in shape.rects) / area
        ys, xs = np.mgrid[y0:y1, x0:x1] + 0.5                                      # pixel centres
        assert ((ink * xs).sum() / ink.sum() / k, (ink * ys).sum() / ink.sum() / k) == pytest.approx(
            (cx, cy), abs=0.005)


def test_files_do_not_depend_on_the_users_matplotlib_settings():
    station = room301()
    layout = ms.layout_sheet(station, fake_patterns(station), "A4")
    png, pdf = ms.png_bytes(layout, 100.0), ms.pdf_bytes(layout)
    with matplotlib.rc_context({"savefig.bbox": "tight", "savefig.facecolor": "red", "path.snap": True,
                                "patch.antialiased": False, "pdf.fonttype": 3, "font.size": 30,
                                "text.color": "blue"}):
        assert ms.png_bytes(layout, 100.0) == png
        assert ms.pdf_bytes(layout) == pdf


# --------------------------------------------------------------------------------------------
# Real sheets: OpenCV patterns, measured and detected in the rendered pages
# --------------------------------------------------------------------------------------------

def measure(gray, dpi, dictionary):
    """Detect the markers (cv2.aruco.ArucoDetector) and measure each black square: returns
    [(id, centre x mm, centre y mm, width mm, height mm, corner 0 is top-left)] left to right."""
    import cv2
    detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, dictionary)),
                                       cv2.aruco.DetectorParameters())
    scale = 0.25        # detect at 150 dpi (fast); measure at full resolution
    small = cv2.resize(gray, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    corners, ids, _ = detector.detectMarkers(small)
    assert ids is not None
    ink = (255.0 - gray.astype(np.float64)) / 255.0
    px = MM / dpi
    found = []
    for c, i in zip(corners, ids.reshape(-1)):
        c = (c.reshape(4, 2) + 0.5) / scale - 0.5
        x0, y0 = c.min(axis=0)
        x1, y1 = c.max(axis=0)
        side = ((x1 - x0) + (y1 - y0)) / 2.0
        cell = side / 8.0
        pad = int(cell)         # well inside the 10 mm white quiet zone
        # Top border row (all black, white around): ink summed along x = width; its centroid = centre x.
        rows = slice(int(y0 + 0.3 * cell), int(y0 + 0.7 * cell))
        cols = slice(int(x0) - pad, int(x1) + pad)
        band = ink[rows, cols]
        width = band.sum(axis=1).mean()
        xs = np.arange(cols.start, cols.stop) + 0.5       # pixel centres, edges at integers
        cx = float((band * xs).sum() / band.sum())
        band = ink[slice(int(y0) - pad, int(y1) + pad), slice(int(x0 + 0.3 * cell), int(x0 + 0.7 * cell))]
        height = band.sum(axis=0).mean()
        ys = np.arange(int(y0) - pad, int(y1) + pad) + 0.5
        cy = float((band.T * ys).sum() / band.sum())
        top_left = int(np.argmin(c.sum(axis=1))) == 0
        found.append((int(i), cx * px, cy * px, width * px, height * px, top_left))
    return sorted(found, key=lambda f: f[1])


def scale_line_mm(gray, dpi, layout):
    """Distance (mm) between the centres of the scale line's end ticks, measured below the bar."""
    k = dpi / MM
    x0, y, length = layout.scale_line
    row = int(round((y + 2.0) * k))          # 2 mm below the bar: only the two end ticks reach
    ink = (255.0 - gray[row - 2:row + 3].astype(np.float64)).mean(axis=0) / 255.0
    xs = np.arange(ink.size) + 0.5
    mid = int(round((x0 + length / 2) * k))
    left = float((ink[:mid] * xs[:mid]).sum() / ink[:mid].sum())
    right = float((ink[mid:] * xs[mid:]).sum() / ink[mid:].sum())
    return (right - left) / k


def check_sheet(gray, dpi, station, layout):
    found = measure(gray, dpi, station.dictionary)
    # All ids, left to right as a viewer facing the station sees them, each upright.
    assert [f[0] for f in found] == [2, 1, 0]
    assert all(f[5] for f in found)
    for _, cx, cy, w, h, _ in found:
        assert w == pytest.approx(50.0, abs=0.1) and h == pytest.approx(50.0, abs=0.1)
    assert np.diff([f[1] for f in found]) == pytest.approx([100.0, 100.0], abs=0.1)
    assert np.ptp([f[2] for f in found]) < 0.1
    # ... and where the layout put them (the page is neither shifted nor scaled).
    for f, m in zip(found, layout.markers):
        assert (f[1], f[2]) == pytest.approx((m.x, m.y), abs=0.1)
    assert scale_line_mm(gray, dpi, layout) == pytest.approx(100.0, abs=0.1)


def poppler_page(data, dpi, tmp_path):
    """A PDF's page rendered by pdftoppm at ``dpi``, 8-bit grey."""
    import cv2
    (tmp_path / "sheet.pdf").write_bytes(data)
    subprocess.run(["pdftoppm", "-r", f"{dpi:g}", "-gray", "-singlefile", str(tmp_path / "sheet.pdf"),
                    str(tmp_path / "page")], check=True, timeout=120)
    gray = cv2.imread(str(tmp_path / "page.pgm"), cv2.IMREAD_GRAYSCALE)
    assert gray is not None
    return gray


def test_marker_pattern_is_opencvs_image():
    cv2 = pytest.importorskip("cv2")
    d = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)
    img = cv2.aruco.generateImageMarker(d, 1, 8, borderBits=1)
    assert ms.marker_pattern("DICT_APRILTAG_36h11", 1) == (img < 128).tolist()
    with pytest.raises(ms.SheetError, match="not in DICT_4X4_50"):
        ms.marker_pattern("DICT_4X4_50", 50)
    with pytest.raises(ms.SheetError, match="unknown cv2.aruco dictionary"):
        ms.marker_pattern("DICT_NOPE", 1)


@pytest.fixture(scope="module")
def sheet_files(tmp_path_factory):
    pytest.importorskip("cv2")
    out = str(tmp_path_factory.mktemp("sheet"))
    station = room301()
    paths = ms.write_sheet(station, out, "A4", dpi=600.0)
    return station, paths


def test_png_sheet_has_its_dpi_true_size_and_detectable_markers(sheet_files):
    import cv2
    station, paths = sheet_files
    png = [p for p in paths if p.endswith(".png")][0]
    with open(png, "rb") as f:
        data = f.read()
    dpi = png_dpi(data)
    assert dpi == pytest.approx(600.0, abs=0.01)
    gray = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_GRAYSCALE)
    layout = ms.station_layout(station, "A4")
    assert gray.shape == (4961, 7016)
    # Printed at its stored DPI, the page is A4 landscape.
    assert (gray.shape[1] * MM / dpi, gray.shape[0] * MM / dpi) == pytest.approx((297.0, 210.0), abs=0.05)
    check_sheet(gray, dpi, station, layout)


@pytest.mark.skipif(shutil.which("pdftoppm") is None, reason="pdftoppm (poppler-utils) not installed")
def test_pdf_sheet_rendered_by_poppler_has_true_size_and_detectable_markers(sheet_files, tmp_path):
    station, paths = sheet_files
    pdf = [p for p in paths if p.endswith(".pdf")][0]
    with open(pdf, "rb") as f:
        gray = poppler_page(f.read(), 600.0, tmp_path)
    assert (gray.shape[1] * MM / 600, gray.shape[0] * MM / 600) == pytest.approx((297.0, 210.0), abs=0.1)
    check_sheet(gray, 600.0, station, ms.station_layout(station, "A4"))


def test_command_line(tmp_path, capsys):
    pytest.importorskip("cv2")
    out = tmp_path / "out"
    assert ms.main(["--station", "room301", "--stations-file", CONFIG, "--out-dir", str(out),
                    "--dpi", "100"]) == 0
    assert sorted(os.listdir(out)) == ["marker_sheet_room301.pdf", "marker_sheet_room301.png"]
    assert "print at 100 %" in capsys.readouterr().out
    with open(out / "marker_sheet_room301.png", "rb") as f:
        assert png_dpi(f.read()) == pytest.approx(100.0, abs=0.01)
    assert ms.main(["--stations-file", CONFIG, "--out-dir", str(out), "--page", "A5"]) == 1
    assert "does not fit page A5 (148 x 210 mm)" in capsys.readouterr().err
    assert ms.main(["--stations-file", CONFIG, "--out-dir", str(out), "--station", "nope"]) == 1
    assert "no station named 'nope'" in capsys.readouterr().err


@pytest.mark.parametrize("fmt", ["png", "pdf"])
def test_text_is_drawn_within_its_layout_width(fmt, tmp_path):
    station = room301()
    layout = ms.layout_sheet(station, fake_patterns(station), "A4")
    dpi = 150.0
    k = dpi / MM
    if fmt == "png":
        page = png_gray(ms.png_bytes(layout, dpi))
    elif shutil.which("pdftoppm") is None:
        pytest.skip("pdftoppm (poppler-utils) not installed")
    else:
        pytest.importorskip("cv2")
        page = poppler_page(ms.pdf_bytes(layout), dpi, tmp_path)
    for t in layout.texts:
        w = ms.text_width(t.text, t.size, t.bold)
        left = t.x - {"left": 0, "centre": w / 2, "right": w}[t.align]
        # The line's ink, searched 5 mm either side: from its start to its end within 1 mm (the
        # glyphs' side bearings), never more than 0.5 mm outside.
        y0, y1 = int((t.y - t.size) * k), int((t.y + 0.3 * t.size) * k)
        c0 = int((left - 5) * k)
        cols = np.nonzero((page[y0:y1, c0:int((left + w + 5) * k)] < 255).any(axis=0))[0]
        ink0, ink1 = (c0 + cols[0]) / k, (c0 + cols[-1] + 1) / k
        assert left - 0.5 <= ink0 <= left + 1.0 and left + w - 1.0 <= ink1 <= left + w + 0.5, t.text


def test_sheet_uses_the_station_dictionary():
    pytest.importorskip("cv2")

    def edit(s):
        s["dictionary"] = "DICT_4X4_50"
    station = station_with(edit)
    layout = ms.station_layout(station, "A4")
    assert {m.cells for m in layout.markers} == {6}             # 4x4 bits + 1-cell border
    assert any("DICT_4X4_50" in t.text for t in layout.texts)
    check_sheet(png_gray(ms.png_bytes(layout, 300.0)), 300.0, station, layout)
