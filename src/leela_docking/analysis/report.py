"""Tables (CSV, Markdown; pure) and plots (matplotlib with the Agg backend, imported only by the
plot functions) of the accuracy analysis."""
from __future__ import annotations

import csv
import math
from typing import Dict, List, Optional, Sequence, Tuple

from . import stats, thesis
from .stats import Threshold

# --------------------------------------------------------------------------------------------
# Formatting
# --------------------------------------------------------------------------------------------

def fmt(value: float, digits: int = 1, scale: float = 1.0) -> str:
    """``value * scale`` with ``digits`` decimals; "-" for nan/None."""
    if value is None or not math.isfinite(value):
        return "-"
    return f"{value * scale:.{digits}f}"


def fmt_threshold(t: Optional[Threshold], scale: float = 100.0, digits: int = 1) -> str:
    """A threshold distance in cm: "12.3", "<=4.5" (met at the near bracket end), ">=600"
    (still met at the far one), "-" (not met in the bracket)."""
    if t is None or t.bound == "none":
        return "-"
    prefix = {"=": "", "<=": "≤", ">=": "≥"}[t.bound]
    return prefix + fmt(t.value, digits, scale)


def fmt_pct(value: float) -> str:
    return "-" if value is None or not math.isfinite(value) else f"{100.0 * value:.0f}"


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---:" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def write_csv(path: str, header: Sequence[str], rows: Sequence[Sequence]) -> None:
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for r in rows:
            w.writerow(["" if (isinstance(v, float) and not math.isfinite(v)) else
                        (f"{v:.6g}" if isinstance(v, float) else v) for v in r])


# --------------------------------------------------------------------------------------------
# Table 6.3
# --------------------------------------------------------------------------------------------

RANGE_COLUMNS = (  # (key in RangeResult.thresholds, column title)
    ("single_detected@90:near", "centre marker d_min ≥90 %"),
    ("single_detected@90:far", "centre marker d_max ≥90 %"),
    ("single_detected@50:far", "centre marker d_max ≥50 %"),
    ("two_detected@90:near", "≥2 markers d_min ≥90 %"),
    ("two_detected@90:far", "≥2 markers d_max ≥90 %"),
    ("fusion_posed@90:far", "fusion pose d_max ≥90 %"),
)


def range_rows(results) -> Tuple[List[str], List[List[str]]]:
    """Table 6.3 in cm: ours (RANGE_COLUMNS) next to the thesis' Alvar and AprilTag."""
    header = ["h [mm]"] + [t + " [cm]" for _, t in RANGE_COLUMNS] + \
             ["Alvar d_min", "Alvar d_max", "AprilTag d_min", "AprilTag d_max"]
    rows = []
    for r in results:
        alvar, april = thesis.alvar_range(r.marker_size), thesis.apriltag_range(r.marker_size)
        rows.append([fmt(r.marker_size, 0, 1000.0)] + [fmt_threshold(r.thresholds.get(k)) for k, _ in RANGE_COLUMNS]
                    + [fmt(v, 1, 100.0) for v in alvar + april])
    return header, rows


def range_csv_rows(results):
    header = ["marker_size_m", "criterion", "level", "end", "distance_m", "bound", "bracket_lo_m",
              "bracket_hi_m", "probes", "frames_per_probe"]
    rows = []
    for r in results:
        for key, t in r.thresholds.items():
            crit, rest = key.split("@")
            level, end = rest.split(":")
            rows.append([r.marker_size, crit, int(level) / 100.0, end, t.value, t.bound, t.bracket[0],
                         t.bracket[1], len(t.probes), r.frames])
    return header, rows


def probe_csv_rows(results):
    from .stats import CRITERIA
    header = ["marker_size_m", "distance_m"] + list(CRITERIA)
    rows = [[r.marker_size, d] + [rates[c] for c in CRITERIA] for r in results for d, rates in r.probes.items()]
    return header, rows


# --------------------------------------------------------------------------------------------
# Figs 6.7 / 6.8
# --------------------------------------------------------------------------------------------

def distance_rows(points) -> Tuple[List[str], List[List[str]]]:
    header = ["d [m]", "single posed [%]", "single dist. err. mean ± sd [mm]", "single abs. yaw err. mean / p95 [°]",
              "fusion posed [%]", "joint [%]", "fusion dist. err. mean ± sd [mm]", "fusion abs. yaw err. mean / p95 [°]"]
    rows = []
    for p in points:
        cells = [fmt(p.distance, 2)]
        for which, errs in (("single", p.single), ("fusion", p.fusion)):
            d = stats.summary(e.distance_error for e in errs)
            y = stats.summary(e.yaw_error_deg for e in errs)
            cells += [fmt_pct(p.rates[which + "_posed"])]
            if which == "fusion":
                cells += [fmt_pct(p.rates["joint"])]
            cells += [f"{fmt(d['mean'], 1, 1e3)} ± {fmt(d['std'], 1, 1e3)}" if d["n"] else "-",
                      f"{fmt(y['mean_abs'], 2)} / {fmt(y['p95_abs'], 2)}" if y["n"] else "-"]
        rows.append(cells)
    return header, rows


def distance_csv_rows(points):
    header = ["distance_m", "method", "frames_posed", "posed_rate", "detected_rate", "joint_rate",
              "dist_err_mean_m", "dist_err_std_m", "dist_err_median_abs_m", "yaw_err_mean_deg",
              "yaw_err_mean_abs_deg", "yaw_err_p95_abs_deg", "rot_err_mean_deg", "time_median_ms"]
    rows = []
    for p in points:
        for which, errs in (("single", p.single), ("fusion", p.fusion)):
            d = stats.summary(e.distance_error for e in errs)
            y = stats.summary(e.yaw_error_deg for e in errs)
            r = stats.summary(e.rotation_error_deg for e in errs)
            rows.append([p.distance, which, d["n"], p.rates[which + "_posed"],
                         p.rates["single_detected"] if which == "single" else p.rates["fusion_posed"],
                         p.rates["joint"] if which == "fusion" else 0.0, d["mean"], d["std"], d["median_abs"],
                         y["mean"], y["mean_abs"], y["p95_abs"], r["mean"],
                         p.single_ms if which == "single" else p.fusion_ms])
    return header, rows


# --------------------------------------------------------------------------------------------
# Fig 6.10
# --------------------------------------------------------------------------------------------

def speed_rows(points) -> Tuple[List[str], List[List[str]]]:
    header = ["ω [rad/s]", "d [m]", "blur [px]", "centre marker detected [%]", "centre marker posed [%]",
              "fusion posed [%]", "joint [%]", "fusion abs. yaw err. mean [°]"]
    rows = []
    for p in sorted(points, key=lambda q: (q.distance, q.speed)):
        y = stats.summary(e.yaw_error_deg for e in p.fusion)
        rows.append([fmt(p.speed, 2), fmt(p.distance, 2), fmt(p.blur_px, 1), fmt_pct(p.rates["single_detected"]),
                     fmt_pct(p.rates["single_posed"]), fmt_pct(p.rates["fusion_posed"]), fmt_pct(p.rates["joint"]),
                     fmt(y["mean_abs"], 2)])
    return header, rows


def speed_csv_rows(points):
    header = ["speed_rad_s", "distance_m", "blur_px", "single_detected", "single_posed", "fusion_posed", "joint",
              "fusion_yaw_err_mean_abs_deg", "fusion_dist_err_mean_m"]
    rows = []
    for p in points:
        y = stats.summary(e.yaw_error_deg for e in p.fusion)
        d = stats.summary(e.distance_error for e in p.fusion)
        rows.append([p.speed, p.distance, p.blur_px, p.rates["single_detected"], p.rates["single_posed"],
                     p.rates["fusion_posed"], p.rates["joint"], y["mean_abs"], d["mean"]])
    return header, rows


def speed_limit(points, criterion: str, level: float = 0.9) -> Dict[float, Optional[float]]:
    """Per distance: the angular speed (rad/s) where ``criterion``'s rate first falls below
    ``level`` (linear interpolation; None when it never does)."""
    out = {}
    for d in sorted({p.distance for p in points}):
        ps = sorted((p for p in points if p.distance == d), key=lambda p: p.speed)
        out[d] = stats.crossing([p.speed for p in ps], [p.rates[criterion] for p in ps], level)
    return out


# --------------------------------------------------------------------------------------------
# Plots
# --------------------------------------------------------------------------------------------

SINGLE_STYLE = {"color": "tab:orange", "marker": "o", "label": "centre marker alone (IPPE_SQUARE)"}
FUSION_STYLE = {"color": "tab:blue", "marker": "s", "label": "three-marker fusion (joint IPPE)"}
THESIS_COLOUR = "0.35"


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plt.rcParams.update({"font.size": 10, "axes.grid": True, "grid.alpha": 0.3, "savefig.dpi": 110})
    return plt


def _note(fig, text):
    fig.text(0.01, 0.005, text, fontsize=7.5, color="0.3", ha="left", va="bottom")


def plot_range(results, path: str, note: str = "") -> None:
    """Table 6.3 as two panels: d_min and d_max against the marker side."""
    plt = _pyplot()
    fig, (a_min, a_max) = plt.subplots(1, 2, figsize=(10, 4.2))
    sizes = [1e3 * r.marker_size for r in results]

    def series(ax, key, scale, **style):
        ys = []
        for r in results:
            t = r.thresholds.get(key)
            ys.append(t.value * scale if t is not None and t.bound != "none" else float("nan"))
        ax.plot(sizes, ys, **style)

    thesis_sizes = sorted(thesis.TABLE_6_3_ALVAR)
    for ax, idx, scale, unit, end in ((a_min, 0, 100.0, "cm", "near"), (a_max, 1, 1.0, "m", "far")):
        ax.plot([1e3 * h for h in thesis_sizes], [thesis.TABLE_6_3_ALVAR[h][idx] * scale for h in thesis_sizes],
                color=THESIS_COLOUR, ls="--", marker="x", label="thesis, Alvar (real webcam, ~50 % for d_max)")
        ax.plot([1e3 * h for h in thesis_sizes], [thesis.TABLE_6_3_APRILTAG[h][idx] * scale for h in thesis_sizes],
                color=THESIS_COLOUR, ls=":", marker="+", label="thesis, AprilTag")
        series(ax, f"single_detected@90:{end}", scale, color="tab:orange", marker="o",
               label="ours, centre marker detected ≥ 90 %")
        if end == "far":
            series(ax, "single_detected@50:far", scale, color="tab:orange", marker="o", ls="--", mfc="none",
                   label="ours, centre marker detected ≥ 50 %")
        series(ax, f"two_detected@90:{end}", scale, color="tab:blue", marker="s",
               label="ours, ≥ 2 station markers detected ≥ 90 %")
        if end == "far":
            series(ax, "fusion_posed@90:far", scale, color="tab:green", marker="^",
                   label="ours, fusion pose output ≥ 90 %")
        ax.set_xlabel("marker side h [mm]")
        ax.set_ylabel(f"{'minimum' if end == 'near' else 'maximum'} detection distance [{unit}]")
    a_min.set_title("Table 6.3: d_min (nearest detection)")
    a_max.set_title("Table 6.3: d_max (farthest detection)")
    a_min.legend(fontsize=7, loc="upper left")
    a_max.legend(fontsize=7, loc="upper left")
    if note:
        _note(fig, note)
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    fig.savefig(path)
    plt.close(fig)


def _rate_panel(ax, points, keys=(("single_posed", SINGLE_STYLE), ("fusion_posed", FUSION_STYLE))):
    xs = [p.distance for p in points]
    for key, style in keys:
        ax.plot(xs, [100.0 * p.rates[key] for p in points], color=style["color"], marker=style["marker"], ms=3)
    ax.set_ylim(-5, 105)
    ax.set_ylabel("pose output [%]")
    ax.set_xlabel("reference distance d [m]")


# The two methods of every error figure: the centre marker alone and the three-marker fusion.
METHODS = ((lambda p: p.single, SINGLE_STYLE), (lambda p: p.fusion, FUSION_STYLE))


def _error_figure():
    """(plt, fig, error axes, pose-output-rate axes) of Figs 6.7 / 6.8."""
    plt = _pyplot()
    fig, (ax, ar) = plt.subplots(2, 1, figsize=(8, 5.6), sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    return plt, fig, ax, ar


def _summaries(points, errs_of, field: str):
    """Distances and stats.summary of ``field`` of one method's errors, where it has any."""
    xs, sms = [], []
    for p in points:
        sm = stats.summary(getattr(e, field) for e in errs_of(p))
        if sm["n"]:
            xs.append(p.distance)
            sms.append(sm)
    return xs, sms


def _finish_error_figure(plt, fig, ar, points, path: str, note: str) -> None:
    _rate_panel(ar, points)
    ar.set_xlim(0, max(p.distance for p in points) * 1.03)
    if note:
        _note(fig, note)
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    fig.savefig(path)
    plt.close(fig)


def plot_distance_error(points, path: str, title: str = "Fig 6.7: distance error (straight on)", note: str = "") -> None:
    """Mean signed distance error (± 1 sd band) of both methods against distance; pose output
    rate below."""
    plt, fig, ax, ar = _error_figure()
    for errs_of, style in METHODS:
        xs, sms = _summaries(points, errs_of, "distance_error")
        m = [1e3 * sm["mean"] for sm in sms]
        s = [1e3 * sm["std"] for sm in sms]
        ax.plot(xs, m, ms=4, **style)
        ax.fill_between(xs, [a - b for a, b in zip(m, s)], [a + b for a, b in zip(m, s)], color=style["color"], alpha=0.18)
    lim = 1e3 * thesis.FIG_6_7_MAX_ERROR_BELOW_1M
    ax.plot([0, 1.0], [lim, lim], color=THESIS_COLOUR, ls="--", label="thesis (Alvar): |error| < 1 cm under 1 m")
    ax.plot([0, 1.0], [-lim, -lim], color=THESIS_COLOUR, ls="--")
    ax.axhline(0, color="k", lw=0.6)
    ax.set_ylabel("distance error, mean ± sd [mm]")
    ax.set_title(title)
    ax.legend(fontsize=8, loc="upper left")
    _finish_error_figure(plt, fig, ar, points, path, note)


def plot_angle_error(points, path: str, title: str = "Fig 6.8: angle (yaw) error (straight on)", note: str = "") -> None:
    """Mean |yaw error| (solid) and its 95th percentile (dashed) against distance, log scale."""
    plt, fig, ax, ar = _error_figure()
    for errs_of, style in METHODS:
        xs, sms = _summaries(points, errs_of, "yaw_error_deg")
        m = [max(sm["mean_abs"], 1e-3) for sm in sms]
        q = [max(sm["p95_abs"], 1e-3) for sm in sms]
        ax.plot(xs, m, ms=4, **dict(style, label=style["label"] + ": mean |error|"))
        ax.plot(xs, q, color=style["color"], ls="--", lw=1, label="... 95th percentile")
    ax.plot([0.2, 1.0], [thesis.FIG_6_8_NEAR_ERROR_DEG] * 2, color=THESIS_COLOUR, lw=2.5, alpha=0.6,
            label="thesis (Alvar): ~5° near, > 10° far")
    ax.plot([1.5, 2.0], [thesis.FIG_6_8_FAR_ERROR_DEG] * 2, color=THESIS_COLOUR, lw=2.5, alpha=0.6)
    ax.set_yscale("log")
    ax.set_ylabel("|yaw error| [deg] (log)")
    ax.set_title(title)
    ax.legend(fontsize=7.5, loc="lower right", ncol=2)
    _finish_error_figure(plt, fig, ar, points, path, note)


def plot_speed(points, path: str, exposure: float, focal: float, note: str = "") -> None:
    """Detection rate against the camera's angular speed, one line style per distance; the
    blur at the image centre on a second x axis."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.6))
    styles = ("-", "--", ":", "-.")
    for k, d in enumerate(sorted({p.distance for p in points})):
        ps = sorted((p for p in points if p.distance == d), key=lambda p: p.speed)
        xs = [p.speed for p in ps]
        ax.plot(xs, [100.0 * p.rates["single_detected"] for p in ps], color=SINGLE_STYLE["color"],
                marker=SINGLE_STYLE["marker"], ms=4, ls=styles[k % 4], label=f"centre marker detected, d = {d:.1f} m")
        ax.plot(xs, [100.0 * p.rates["fusion_posed"] for p in ps], color=FUSION_STYLE["color"],
                marker=FUSION_STYLE["marker"], ms=4, ls=styles[k % 4], label=f"fusion pose output, d = {d:.1f} m")
    ax.axvline(thesis.FIG_6_10_LIMIT, color=THESIS_COLOUR, ls="--", label="thesis (Alvar): degrades above 0.15 rad/s")
    ax.set_xlabel("camera angular speed ω [rad/s]")
    ax.set_ylabel("frames with a detection [%]")
    ax.set_ylim(-5, 105)
    ax.set_title(f"Fig 6.10: detection under motion blur (exposure {1e3 * exposure:.0f} ms)")
    k = exposure * focal
    if k > 0:
        top = ax.secondary_xaxis("top", functions=(lambda w: w * k, lambda b: b / k))
        top.set_xlabel("blur length at the image centre [px]")
    ax.legend(fontsize=7.5, loc="lower left")
    if note:
        _note(fig, note)
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    fig.savefig(path)
    plt.close(fig)
