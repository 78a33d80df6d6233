"""The docs' measured figures are what docs/results/ holds, written by analysis.doc_figures."""
import os

import pytest

from leela_docking.analysis import doc_figures
from leela_docking.analysis.doc_figures import FiguresError, main, read_result, render, rewrite

RESULT_A = ("RESULT suite=thesis runs=20 success=20/20 ci95_low=83.9 lateral_mm_p50=1.50 lateral_mm_p99=5.00 "
            "yaw_deg_p50=0.20 yaw_deg_p99=0.80 dock_s_p50=7.0 rtf=70")
RESULT_B = RESULT_A.replace("success=20/20", "success=19/20").replace("suite=thesis", "suite=wide")


def test_every_block_of_the_docs_is_what_its_result_file_writes(capsys):
    assert main(["--check"]) == 0, (
        "a figures block in README.md or docs/*.md differs from its docs/results/ file (below): save the "
        "bench's output there, then run python3 -m leela_docking.analysis.doc_figures --write\n"
        + capsys.readouterr().err)


def test_every_saved_result_is_shown_and_names_its_command():
    folder = doc_figures.results_dir()
    saved = sorted(os.listdir(folder))
    assert "verify_all.txt" in saved
    assert sorted(set(doc_figures.used_results(doc_figures.doc_paths()))) == saved
    for name in saved:
        with open(os.path.join(folder, name)) as handle:
            first = handle.readline()
        assert first.startswith("# bash bench/"), name
        assert "(20" in first, f"{name}: the first line gives no date"
        assert read_result(os.path.join(folder, name))


def test_the_verification_figures_are_todays_bench_verify_lines():
    lines = read_result(os.path.join(doc_figures.results_dir(), "verify_all.txt"))
    assert [doc_figures.fields_of(line)["suite"] for line in lines] == ["thesis", "wide", "faults", "all"]
    with open(os.path.join(os.path.dirname(doc_figures.results_dir()), "verification.md")) as handle:
        text = handle.read()
    assert "\n".join(lines) in text


@pytest.fixture
def site(tmp_path):
    results = tmp_path / "results"
    results.mkdir()
    (results / "run.txt").write_text(f"# bash bench/verify --suite x   (2026-12-24)\n{RESULT_A}\n# a note\n\n{RESULT_B}\n")
    doc = tmp_path / "doc.md"
    doc.write_text("# Doc\n\nBefore.\n\n<!-- figures: run.txt -->\n```\nRESULT suite=thesis old\n```\n"
                   "<!-- /figures -->\n\n<!-- figures: run.txt table:suites -->\n<!-- /figures -->\nAfter.\n")
    return doc, results


def test_a_stale_block_is_named_and_write_fixes_it(site, capsys):
    doc, results = site
    before = doc.read_text()
    assert main(["--check"], [str(doc)], str(results)) == 1
    err = capsys.readouterr().err
    assert "doc.md:5: the figures block of run.txt" in err and "doc.md:11:" in err and "--write" in err
    assert doc.read_text() == before
    assert main(["--write"], [str(doc)], str(results)) == 0
    assert main(["--check"], [str(doc)], str(results)) == 0
    text = doc.read_text()
    assert f"<!-- figures: run.txt -->\n```\n{RESULT_A}\n{RESULT_B}\n```\n<!-- /figures -->\n" in text
    assert "old" not in text and "# a note" not in text and "2026-12-24" not in text
    assert text.startswith("# Doc\n\nBefore.\n\n") and text.endswith("<!-- /figures -->\nAfter.\n")
    assert "| thesis | 20/20 | 83.9 % | 1.50 / 5.00 | 0.20 / 0.80 | 7.0 | 70 |" in text
    assert "| wide | 19/20 |" in text
    # a second --write changes nothing
    assert main(["--write"], [str(doc)], str(results)) == 0 and doc.read_text() == text


def test_a_changed_result_file_makes_its_block_stale(site):
    doc, results = site
    assert main(["--write"], [str(doc)], str(results)) == 0
    (results / "run.txt").write_text(f"# bash bench/verify --suite x   (2026-12-25)\n{RESULT_B}\n")
    assert main(["--check"], [str(doc)], str(results)) == 1
    assert main(["--write"], [str(doc)], str(results)) == 0
    assert RESULT_A not in doc.read_text() and RESULT_B in doc.read_text()


def test_an_unknown_result_file_is_a_clear_error(site, capsys):
    doc, results = site
    doc.write_text(doc.read_text() + "<!-- figures: missing.txt -->\n<!-- /figures -->\n")
    before = doc.read_text()
    assert main(["--check"], [str(doc)], str(results)) == 2
    err = capsys.readouterr().err
    assert "unknown result file 'missing.txt'" in err and "doc.md:14" in err and "run.txt" in err
    assert main(["--write"], [str(doc)], str(results)) == 2
    assert doc.read_text() == before


@pytest.mark.parametrize("doc, message", [
    ("<!-- figures: run.txt -->\nx\n", "not closed"),
    ("x\n<!-- /figures -->\n", "without its opening marker"),
    ("<!-- figures: run.txt -->\n<!-- figures: run.txt -->\n<!-- /figures -->\n", "opens inside"),
    ("<!-- figures run.txt -->\n<!-- /figures -->\n", "must read"),
    ("<!-- figures: run.txt pie -->\n<!-- /figures -->\n", "unknown rendering 'pie'"),
    ("<!-- figures: ../run.txt -->\n<!-- /figures -->\n", "unknown result file"),
])
def test_malformed_blocks_are_errors(site, doc, message):
    _, results = site
    with pytest.raises(FiguresError, match=message):
        rewrite(doc, "doc.md", str(results))


def test_a_result_file_must_say_what_produced_it(tmp_path):
    (tmp_path / "bare.txt").write_text(f"{RESULT_A}\n")
    with pytest.raises(FiguresError, match="first line must be a comment"):
        render("bare.txt", "lines", str(tmp_path))
    (tmp_path / "empty.txt").write_text("# bash bench/verify   (2026-12-24)\n")
    with pytest.raises(FiguresError, match="no result lines"):
        render("empty.txt", "lines", str(tmp_path))


def test_a_table_names_a_missing_field(tmp_path):
    (tmp_path / "soak.txt").write_text("# bash bench/soak   (2026-12-24)\nRESULT cycles=2/2 failures=0\n")
    with pytest.raises(FiguresError, match="no field 'suite'"):
        render("soak.txt", "table:suites", str(tmp_path))


def test_the_mount_table_reads_the_benchs_lines(tmp_path):
    (tmp_path / "mount.txt").write_text(
        "# bash bench/calibrate_mount   (2026-12-24)\ntrial 0: ...\n"
        "uncalibrated: docked 40/40, contact yaw -0.68 +- 0.26 deg, lateral +6.77 +- 0.92 mm\n"
        "  calibrated: docked 39/40, contact yaw -0.08 +- 0.43 deg, lateral -0.09 +- 0.96 mm\n")
    assert render("mount.txt", "table:mount_contact", str(tmp_path)) == [
        "| | contact yaw (deg) | contact lateral (mm) | docked |",
        "|---|---|---|---|",
        "| URDF as shipped, camera 2 deg / 5 mm off | -0.68 +- 0.26 | +6.77 +- 0.92 | 40/40 |",
        "| calibrated from 10 cycles | -0.08 +- 0.43 | -0.09 +- 0.96 | 39/40 |"]


def test_the_trials_table_reads_each_trial_line_and_skips_a_refused_one(tmp_path):
    (tmp_path / "mount.txt").write_text(
        "# bash bench/calibrate_mount   (2026-12-24)\n"
        "trial 0: true +2.000 deg / +5.00 mm, 10/10 docked: estimate +2.007 deg / +5.13 mm (error +0.007 deg, "
        "+0.13 mm sideways, -0.06 mm forward (not applied); sigma 0.023 deg, 0.31 mm; odometry turns x 1.0148; 9.1 s)\n"
        "trial 1: true -1.200 deg / +3.10 mm, 4/10 docked: REFUSED: too few docked cycles\n"
        "RESULT mount_calibration trials=2 cycles=10 refused=1\n")
    assert render("mount.txt", "table:mount_trials", str(tmp_path)) == [
        "| trial | camera off its URDF mount | docked | estimate | error | sigma |",
        "|---|---|---|---|---|---|",
        "| 0 | +2.000 deg / +5.00 mm | 10/10 | +2.007 deg / +5.13 mm | +0.007 deg / +0.13 mm | 0.023 deg / 0.31 mm |"]


def test_the_station_manager_table_has_a_row_per_run(tmp_path):
    line = ("RESULT station_manager requests=400 clients=8 granted=400 refused=0 errors=0 violations=0 "
            "reserve_ms_p50={p50} reserve_ms_p95=40.1 release_ms_p50=9.0 rps={rps} burst=100 "
            "burst_reserve_ms_p95=1500 burst_reserve_ms_max=3020 burst_warm_reserve_ms_p95=300 "
            "burst_warm_reserve_ms_max=410 map_cost_ms=2.10\n")
    (tmp_path / "sm.txt").write_text("# bash bench/station_manager   (2026-12-24)\n"
                                     + line.format(p50=11.0, rps=166.0) + line.format(p50=28.0, rps=388.0))
    rows = render("sm.txt", "table:station_manager", str(tmp_path))
    assert len(rows) == 4 and rows[2].startswith("| 166.0 | 11.0 / 40.1 | 9.0 | 3020 | 410 | 2.10 | 0 | 0 |")
    assert rows[3].startswith("| 388.0 | 28.0 / 40.1 |")


def test_a_table_can_show_only_the_lines_it_names(tmp_path):
    row = ("RESULT variant={v} behaviour={b} suite=wide runs=200 success=199/200 ci95_low=97.2 lateral_mm_p50=1.5 "
           "lateral_mm_p99=4.6 yaw_deg_p50=0.2 yaw_deg_p99=1.1 dock_s_p50=12.0 rtf=100\n")
    (tmp_path / "g.txt").write_text("# bash bench/guidance_table   (2026-12-24)\n" + row.format(v="1", b="thesis")
                                    + row.format(v="graceful", b="extended"))
    rows = render("g.txt", "table:guidance_extended", str(tmp_path))
    assert rows[2:] == ["| graceful | wide | 199/200 | 1.5 / 4.6 | 0.2 / 1.1 | 12.0 |"]
