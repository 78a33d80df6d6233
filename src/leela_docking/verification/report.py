"""The verifier's report: statistics of the run records, the RESULT line, summary.md, plots.

Errors at contact are the ground truth's (``alignment_source`` ground_truth) for simulated
runs: lateral = the robot's plates off the station normal, longitudinal = the plates' distance
from the face along the normal (negative: pressed into the compliant plates), yaw = the heading
off facing the station. Percentiles are of absolute values, over the successful runs.
"""
from __future__ import annotations

import collections
import json
import math
import os
from typing import Any, Dict, Iterable, List, Mapping, Sequence

import numpy as np

from ..core.errors import ConfigError

Z95 = 1.959963984540054     # two-sided 95 % normal quantile


def wilson_interval(successes: int, n: int, z: float = Z95) -> "tuple[float, float]":
    """The Wilson score interval of a success rate (0..1); (0, 1) for n = 0."""
    if n <= 0:
        return 0.0, 1.0
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def percentile(values: Sequence[float], q: float) -> float:
    """The q-th percentile (0..100, linear interpolation); NaN for no values."""
    return float(np.percentile(np.asarray(values, dtype=float), q)) if len(values) else math.nan


def failure_class(record: Mapping[str, Any]) -> str:
    return "" if record.get("success") else (record.get("failure") or "unknown")


def summarize(records: Sequence[Mapping[str, Any]]) -> Dict[str, Any]:
    """The figures of one suite's records."""
    n = len(records)
    ok = [r for r in records if r.get("success")]
    low, high = wilson_interval(len(ok), n)
    lateral = [abs(r["lateral_mm"]) for r in ok if r.get("lateral_mm") is not None]
    longitudinal = [r["longitudinal_mm"] for r in ok if r.get("longitudinal_mm") is not None]
    yaw = [abs(r["yaw_deg"]) for r in ok if r.get("yaw_deg") is not None]
    dock = [r["dock_time_s"] for r in ok if r.get("dock_time_s") is not None]
    sim = sum(r.get("sim_time_s") or 0.0 for r in records)
    wall = sum(r.get("wall_time_s") or 0.0 for r in records)
    classes: Dict[str, List[str]] = collections.defaultdict(list)
    for r in records:
        c = failure_class(r)
        if c:
            classes[c].append(r.get("run_id", ""))
    return {
        "runs": n, "success": len(ok), "rate": len(ok) / n if n else math.nan,
        "ci95_low": low, "ci95_high": high,
        "lateral_mm_p50": percentile(lateral, 50), "lateral_mm_p99": percentile(lateral, 99),
        "longitudinal_mm_p50": percentile(longitudinal, 50),
        "yaw_deg_p50": percentile(yaw, 50), "yaw_deg_p99": percentile(yaw, 99),
        "dock_s_p50": percentile(dock, 50), "dock_s_p90": percentile(dock, 90),
        "sim_time_s": sim, "wall_time_s": wall, "rtf": sim / wall if wall > 0 else math.nan,
        "failures": {c: sorted(ids) for c, ids in sorted(classes.items(), key=lambda kv: -len(kv[1]))},
    }


def _f(value: float, digits: int) -> str:
    return "nan" if value is None or not math.isfinite(value) else f"{value:.{digits}f}"


def result_line(suite: str, s: Mapping[str, Any]) -> str:
    return (f"RESULT suite={suite} runs={s['runs']} success={s['success']}/{s['runs']} "
            f"ci95_low={_f(100 * s['ci95_low'], 1)} lateral_mm_p50={_f(s['lateral_mm_p50'], 2)} "
            f"lateral_mm_p99={_f(s['lateral_mm_p99'], 2)} yaw_deg_p50={_f(s['yaw_deg_p50'], 2)} "
            f"yaw_deg_p99={_f(s['yaw_deg_p99'], 2)} dock_s_p50={_f(s['dock_s_p50'], 1)} rtf={_f(s['rtf'], 0)}")


def failure_counts(s: Mapping[str, Any]) -> str:
    """``CLASS:n,CLASS:n`` of a summary's failure classes (most first), ``none`` without any."""
    return ",".join(f"{c}:{len(ids)}" for c, ids in s["failures"].items()) or "none"


def sweep_line(suite: str, param: str, value: str, s: Mapping[str, Any]) -> str:
    """One value of ``bench/verify --sweep``: the RESULT line's figures of its runs."""
    return (f"SWEEP suite={suite} param={param} value={value} runs={s['runs']} success={s['success']}/{s['runs']} "
            f"ci95_low={_f(100 * s['ci95_low'], 1)} lateral_mm_p99={_f(s['lateral_mm_p99'], 2)} "
            f"yaw_deg_p99={_f(s['yaw_deg_p99'], 2)} dock_s_p50={_f(s['dock_s_p50'], 1)} "
            f"failures={failure_counts(s)}")


def sweep_markdown(title: str, param: str, rows: Sequence["tuple[str, Mapping[str, Any]]"],
                   meta: Mapping[str, Any], plot: str = "") -> str:
    """sweep.md: one table row per value of the swept parameter (``rows``: (value, summary))."""
    lines = [f"# {title}", ""]
    for key, value in meta.items():
        lines.append(f"- {key}: {value}")
    lines += ["", f"| {param} | runs | success | 95 % CI | lateral mm p50 / p99 | yaw deg p50 / p99 | "
                  "dock s p50 / p90 | failures |",
              "|---|---|---|---|---|---|---|---|"]
    for value, s in rows:
        failures = ", ".join(f"{c} {len(ids)}" for c, ids in s["failures"].items()) or "-"
        lines.append(f"| {value} | {s['runs']} | {s['success']} ({_f(100 * s['rate'], 1)} %) | "
                     f"{_f(100 * s['ci95_low'], 1)}-{_f(100 * s['ci95_high'], 1)} % | "
                     f"{_f(s['lateral_mm_p50'], 2)} / {_f(s['lateral_mm_p99'], 2)} | "
                     f"{_f(s['yaw_deg_p50'], 2)} / {_f(s['yaw_deg_p99'], 2)} | "
                     f"{_f(s['dock_s_p50'], 1)} / {_f(s['dock_s_p90'], 1)} | {failures} |")
    if plot:
        lines += ["", f"![sweep]({os.path.basename(plot)})"]
    return "\n".join(lines) + "\n"


def write_jsonl(path: str, records: Iterable[Mapping[str, Any]]) -> None:
    with open(path, "w") as f:
        for r in records:
            f.write(json.dumps(r, sort_keys=True) + "\n")


def read_jsonl(path: str) -> List[Dict[str, Any]]:
    """The checked records of a runs.jsonl (records.read_records: a bad line is named)."""
    from ..cycles.records import read_records
    return read_records(path)


def markdown(title: str, summaries: Mapping[str, Mapping[str, Any]], meta: Mapping[str, Any],
             plots: Sequence[str] = ()) -> str:
    """summary.md: one table row per suite, the failure classes with their run ids, the plots."""
    lines = [f"# {title}", ""]
    for key, value in meta.items():
        lines.append(f"- {key}: {value}")
    lines += ["", "| suite | runs | success | 95 % CI | lateral mm p50 / p99 | yaw deg p50 / p99 | "
                  "longitudinal mm p50 | dock s p50 / p90 | rtf |",
              "|---|---|---|---|---|---|---|---|---|"]
    for suite, s in summaries.items():
        lines.append(f"| {suite} | {s['runs']} | {s['success']} ({_f(100 * s['rate'], 1)} %) | "
                     f"{_f(100 * s['ci95_low'], 1)}-{_f(100 * s['ci95_high'], 1)} % | "
                     f"{_f(s['lateral_mm_p50'], 2)} / {_f(s['lateral_mm_p99'], 2)} | "
                     f"{_f(s['yaw_deg_p50'], 2)} / {_f(s['yaw_deg_p99'], 2)} | {_f(s['longitudinal_mm_p50'], 2)} | "
                     f"{_f(s['dock_s_p50'], 1)} / {_f(s['dock_s_p90'], 1)} | {_f(s['rtf'], 0)} |")
    for suite, s in summaries.items():
        if not s["failures"]:
            continue
        lines += ["", f"## Failures of {suite}", "", "| class | runs | run ids (replay: bash bench/verify --replay ID) |",
                  "|---|---|---|"]
        for c, ids in s["failures"].items():
            shown = ", ".join(ids[:8]) + (f", ... ({len(ids) - 8} more)" if len(ids) > 8 else "")
            lines.append(f"| {c} | {len(ids)} | {shown} |")
    if plots:
        lines += ["", "## Plots", ""]
        lines += [f"![{os.path.splitext(os.path.basename(p))[0]}]({os.path.basename(p)})" for p in plots]
    return "\n".join(lines) + "\n"


# -- plots ---------------------------------------------------------------------------------------

def save_figure(plt, fig, path: str, title: str = "") -> None:
    """Title (as a suptitle, when given), lay out, write and close ``fig``."""
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _station_outline(ax, records: Sequence[Mapping[str, Any]] = ()) -> None:
    """The body of the runs' station (stations.yaml; the first run's), in the station frame."""
    face_width, depth = 0.4, 0.2
    name = next((r.get("config", {}).get("station") for r in records if r.get("config", {}).get("station")), None)
    if name:
        from .runner import package_files
        try:
            station = package_files()["stations"].get(name)
            face_width, depth = station.face_width, station.depth
        except ConfigError:             # a record of a station this package does not know
            pass
    ax.fill([0, 0, -depth, -depth], [-face_width / 2, face_width / 2, face_width / 2, -face_width / 2],
            color="0.6", zorder=1)
    ax.annotate("station", (-depth / 2, 0), ha="center", va="center", rotation=90, fontsize=7)


def plot_success_map(records: Sequence[Mapping[str, Any]], path: str, title: str) -> None:
    """Start poses in the station frame (x out of the face, y to its left), an arrow per run's
    heading, green for success, red for failure."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 6))
    draw_success_map(ax, records, title)
    save_figure(plt, fig, path)


def draw_success_map(ax, records: Sequence[Mapping[str, Any]], title: str) -> None:
    """The success map of ``records`` on the matplotlib axes ``ax``."""
    _station_outline(ax, records)
    for ok, colour, label in ((True, "tab:green", "docked"), (False, "tab:red", "failed")):
        starts = [r["start_station_frame"] for r in records
                  if r.get("start_station_frame") and bool(r.get("success")) == ok]
        if not starts:
            continue
        a = np.array(starts)
        ax.quiver(a[:, 0], a[:, 1], np.cos(a[:, 2]), np.sin(a[:, 2]), color=colour, angles="xy",
                  scale_units="xy", scale=12, width=0.003, zorder=3 if not ok else 2,
                  label=f"{label} ({len(a)})")
    ax.set_aspect("equal")
    ax.set_xlabel("x from the face along its normal (m)")
    ax.set_ylabel("y along the face (m)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)


def plot_error_histograms(records: Sequence[Mapping[str, Any]], path: str, title: str) -> None:
    plt = _pyplot()
    ok = [r for r in records if r.get("success")]
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    for ax, key, unit in zip(axes, ("lateral_mm", "longitudinal_mm", "yaw_deg"), ("mm", "mm", "deg")):
        values = [r[key] for r in ok if r.get(key) is not None]
        if values:
            ax.hist(values, bins=min(60, max(10, len(values) // 10)), color="tab:blue", alpha=0.8)
        ax.set_xlabel(f"{key.replace('_', ' ').rsplit(' ', 1)[0]} at contact ({unit})")
        ax.set_ylabel("runs")
        ax.grid(alpha=0.3)
    save_figure(plt, fig, path, title)


def plot_failure_paths(records: Sequence[Mapping[str, Any]], path: str, title: str, limit: int = 40) -> None:
    """The docking paths of (up to ``limit``) failed runs in the station frame, labelled by class."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 6))
    _station_outline(ax, records)
    failed = [r for r in records if not r.get("success") and r.get("path")][:limit]
    classes = sorted({failure_class(r) for r in failed})
    colours = {c: plt.cm.tab10(i % 10) for i, c in enumerate(classes)}
    labelled = set()
    for r in failed:
        p = np.array(r["path"])
        c = failure_class(r)
        ax.plot(p[:, 0], p[:, 1], color=colours[c], lw=1, alpha=0.8,
                label=None if c in labelled else c)
        ax.plot(p[-1, 0], p[-1, 1], "x", color=colours[c])
        labelled.add(c)
    if not failed:
        ax.text(0.5, 0.5, "no failed run with a path", transform=ax.transAxes, ha="center")
    ax.set_aspect("equal")
    ax.set_xlabel("x from the face along its normal (m)")
    ax.set_ylabel("y along the face (m)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    if labelled:
        ax.legend(loc="upper right", fontsize=8)
    save_figure(plt, fig, path)


def write_plots(records: Sequence[Mapping[str, Any]], folder: str, suite: str) -> List[str]:
    paths = [os.path.join(folder, f"{suite}_success_map.png"), os.path.join(folder, f"{suite}_errors.png"),
             os.path.join(folder, f"{suite}_failure_paths.png")]
    plot_success_map(records, paths[0], f"{suite}: start poses by outcome")
    plot_error_histograms(records, paths[1], f"{suite}: alignment at contact (successful runs)")
    plot_failure_paths(records, paths[2], f"{suite}: paths of failed runs")
    return paths


def plot_sweep(values: Sequence[float], summaries: Sequence[Mapping[str, Any]], path: str, title: str,
               param: str) -> None:
    """Success rate with its Wilson 95 % interval (above) and the median dock time of the
    successful runs (below) against the swept value."""
    plt = _pyplot()
    order = sorted(range(len(values)), key=lambda i: values[i])
    x = np.array([values[i] for i in order], dtype=float)
    ss = [summaries[i] for i in order]
    rate = np.array([100 * s["rate"] for s in ss])
    low = np.array([100 * s["ci95_low"] for s in ss])
    high = np.array([100 * s["ci95_high"] for s in ss])
    dock = np.array([s["dock_s_p50"] for s in ss], dtype=float)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    top.fill_between(x, low, high, color="tab:blue", alpha=0.2, label="Wilson 95 % interval")
    # (clipped: at 0 or N of N successes the bound equals the rate but for rounding)
    top.errorbar(x, rate, yerr=[np.maximum(rate - low, 0.0), np.maximum(high - rate, 0.0)], fmt="o-",
                 color="tab:blue", capsize=3,
                 label="success rate")
    top.set_ylabel("success (%)")
    top.set_ylim(0, 105)
    top.grid(alpha=0.3)
    top.legend(loc="lower left", fontsize=8)
    bottom.plot(x, dock, "o-", color="tab:orange")
    bottom.set_ylabel("dock time p50 (s, docked runs)")
    bottom.set_xlabel(param)
    bottom.grid(alpha=0.3)
    save_figure(plt, fig, path, title)
