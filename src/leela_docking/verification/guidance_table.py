"""The thesis' comparison of the guidance variants (7.3.3, SPEC 5), reproduced and extended.

Every variant of ``guidance.VARIANTS`` runs the same runs of the ``thesis``, ``wide`` and
``faults`` suites twice: once as the thesis ran it (no blind legs, no re-acquire turn, no
retries: config/docking_thesis.yaml) and once with the behaviours added beyond the thesis
(``EXTENDED``: config/docking.yaml's defaults). The table gives, per variant, behaviour set and suite, the success rate
with its Wilson 95 % interval, the failure classes, the errors at contact and the dock time,
beside the thesis' own verdict on the real robot; a bar plot shows the success rates.

    bash bench/guidance_table [--runs N] [--workers N] [--out DIR]

writes ``DIR/guidance_comparison.md`` and ``DIR/guidance_comparison.png`` (default: docs/) and
prints one ``RESULT variant=V behaviour=B suite=S ...`` line per row.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from typing import Any, Dict, List, Mapping, Sequence

from ..core.guidance import VARIANTS
from . import report, runner, suites

SUITES = ("thesis", "wide", "faults")
# The thesis' verdicts on the real robot (7.3.3): what each variant did there.
THESIS_VERDICT = {"1": "only on the normal", "2a": "robust (the thesis' choice)", "2b": "unstable",
                  "3a": "< 50 %", "3b": "~25 %", "graceful": "not in the thesis"}
# The thesis' behaviour (config/docking_thesis.yaml, over config/docking.yaml) and the behaviours
# beyond it (config/docking.yaml's own values of the same parameters).
THESIS_BEHAVIOUR = runner.package_files()["docking_thesis"]
EXTENDED = {name: runner.package_files()["docking"][name] for name in THESIS_BEHAVIOUR}
BEHAVIOURS = {"thesis": THESIS_BEHAVIOUR, "extended": EXTENDED}
DEFAULT_OUT = os.path.normpath(os.path.join(runner.CONFIG_DIR, "..", "docs"))


def configs_for(suite_name: str, runs: int, variant: str, overrides: Mapping[str, Any]) -> List[Dict[str, Any]]:
    """The suite's first ``runs`` runs with ``variant`` and the docking ``overrides``."""
    stations = runner.package_files()["stations"]
    configs = suites.draw_runs(suites.load_suite(suite_name, stations), runs, stations, guidance=variant)
    for config in configs:
        config["docking"] = dict(config["docking"], **overrides)
    return configs


def compare(runs: int, workers: int, variants: Sequence[str] = VARIANTS,
            behaviours: Mapping[str, Mapping[str, Any]] = BEHAVIOURS,
            suite_names: Sequence[str] = SUITES, progress=print) -> List[Dict[str, Any]]:
    """One row per (variant, behaviour, suite): its summary (report.summarize) and names."""
    rows = []
    with runner.local_executor(workers) as executor:
        for variant in variants:
            for behaviour, overrides in behaviours.items():
                for suite_name in suite_names:
                    started = time.perf_counter()
                    records = list(runner.run_many(configs_for(suite_name, runs, variant, overrides), executor))
                    summary = report.summarize(records)
                    rows.append({"variant": variant, "behaviour": behaviour, "suite": suite_name,
                                 "summary": summary})
                    progress(f"guidance_table: {variant} {behaviour} {suite_name}: "
                             f"{summary['success']}/{summary['runs']} in {time.perf_counter() - started:.0f} s")
    return rows


def result_line(row: Mapping[str, Any]) -> str:
    s = row["summary"]
    return (f"RESULT variant={row['variant']} behaviour={row['behaviour']} "
            + report.result_line(row["suite"], s)[len("RESULT "):])


def _failures(s: Mapping[str, Any]) -> str:
    classes = s.get("failures") or {}
    return ", ".join(f"{name} {len(ids)}" for name, ids in sorted(classes.items(), key=lambda kv: -len(kv[1]))) or "-"


def markdown(rows: Sequence[Mapping[str, Any]], runs: int, command: str) -> str:
    f = report._f
    lines = ["# Guidance variants: the thesis' comparison, reproduced and extended", "",
             f"`{command}` ({runs} runs per suite; the same runs for every variant). *thesis*: the "
             "variant as the thesis ran it; *extended*: with the blind legs, the re-acquire turn and "
             f"retries ({', '.join(f'{k} {v:g}' for k, v in EXTENDED.items())}). Errors at contact: "
             "absolute, over the docked runs, from the ground truth.", "",
             "![success rates](guidance_comparison.png)", "",
             "| variant | thesis' verdict (robot) | behaviour | suite | docked | 95 % CI | failures | "
             "lateral mm p50 / p99 | yaw deg p50 / p99 | dock s p50 |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for row in rows:
        s = row["summary"]
        lines.append(
            f"| {row['variant']} | {THESIS_VERDICT.get(row['variant'], '')} | {row['behaviour']} | {row['suite']} | "
            f"{s['success']}/{s['runs']} | {100 * s['ci95_low']:.1f}-{100 * s['ci95_high']:.1f} % | {_failures(s)} | "
            f"{f(s['lateral_mm_p50'], 2)} / {f(s['lateral_mm_p99'], 2)} | {f(s['yaw_deg_p50'], 2)} / "
            f"{f(s['yaw_deg_p99'], 2)} | {f(s['dock_s_p50'], 1)} |")
    return "\n".join(lines) + "\n"


def plot(rows: Sequence[Mapping[str, Any]], path: str) -> None:
    plt = report._pyplot()
    import numpy as np
    labels = []
    for row in rows:
        label = f"{row['variant']} {row['behaviour']}"
        if label not in labels:
            labels.append(label)
    fig, ax = plt.subplots(figsize=(11, 4.5))
    width = 0.8 / len(SUITES)
    x = np.arange(len(labels))
    for k, suite_name in enumerate(SUITES):
        rates = [next((100 * r["summary"]["rate"] for r in rows
                       if f"{r['variant']} {r['behaviour']}" == label and r["suite"] == suite_name), np.nan)
                 for label in labels]
        ax.bar(x + (k - (len(SUITES) - 1) / 2) * width, rates, width, label=suite_name)
    ax.set_xticks(x)
    ax.set_xticklabels(labels, rotation=30, ha="right")
    ax.set_ylabel("docked, %")
    ax.set_ylim(0, 105)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0))
    report.save_figure(plt, fig, path, "guidance variants: success rate per suite")


def main(argv: Sequence[str] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=200, help="runs per suite (default 200)")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--out", default=DEFAULT_OUT)
    ap.add_argument("--variants", default=",".join(VARIANTS), help="comma-separated (default: all)")
    args = ap.parse_args(argv)
    variants = [v for v in args.variants.split(",") if v]
    unknown = [v for v in variants if v not in VARIANTS]
    if unknown or args.runs < 1:
        ap.error(f"unknown variants {unknown} (known: {list(VARIANTS)})" if unknown else "--runs must be >= 1")
    rows = compare(args.runs, args.workers, variants, progress=lambda m: print(m, file=sys.stderr))
    os.makedirs(args.out, exist_ok=True)
    command = "bash bench/guidance_table " + " ".join(argv if argv is not None else sys.argv[1:])
    with open(os.path.join(args.out, "guidance_comparison.md"), "w") as f:
        f.write(markdown(rows, args.runs, command.strip()))
    plot(rows, os.path.join(args.out, "guidance_comparison.png"))
    for row in rows:
        print(result_line(row))
    return 0


if __name__ == "__main__":
    sys.exit(main())
