"""``quadcrawl report``: stages, verdicts, the self-contained page, and nothing overwritten."""

from __future__ import annotations

import json
import re

import pytest

from quadcrawl import cli
from quadcrawl.design import PAPER_SEQUENCE, load_design
from quadcrawl.errors import QuadcrawlError
from quadcrawl.output import MARKER
from quadcrawl.reports import check_stages, page, pipeline
from quadcrawl.reports.pipeline import STAGES, Status, run_report, write_report


@pytest.fixture(scope="module")
def gait_and_export(design):
    """A report of the two quick stages (shared: about 3 s)."""
    return run_report(design, stages=("gait", "export"))


def test_quick_stages_pass_on_the_reference_robot(gait_and_export) -> None:
    stages = {s.name: s for s in gait_and_export.stages}
    assert [s.name for s in gait_and_export.stages] == ["gait", "export"]  # running order
    assert stages["gait"].status is Status.PASSED and stages["gait"].summary["feasible"]
    assert not stages["gait"].summary["paper_gait"]["feasible"]  # a finding, not a verdict
    assert stages["export"].status is Status.PASSED
    assert max(stages["export"].summary["max_difference"].values()) <= 1e-12
    assert gait_and_export.exit_code == 0


def test_page_is_self_contained_and_matches_its_markdown(gait_and_export, tmp_path) -> None:
    written = write_report(gait_and_export, tmp_path)
    html = (tmp_path / "index.html").read_text()
    assert MARKER in html[:512]
    assert not re.search(r"""(src|href)=["']?(https?:|//|figures/)""", html)
    images = re.findall(r'<img [^>]*src="([^"]+)"', html)
    assert images and all(src.startswith("data:image/png;base64,") for src in images)
    markdown = (tmp_path / "report.md").read_text()
    linked = re.findall(r"!\[[^\]]*\]\((figures/[^)]+)\)", markdown)
    assert len(linked) == len(images)
    assert all((tmp_path / name).is_file() for name in linked)
    summary = json.loads((tmp_path / "report.json").read_text())
    assert summary["stages"]["gait"]["status"] == "passed"
    assert {p.name for p in written} >= {"index.html", "report.md", "report.json",
                                         "quadcrawl.h", "Makefile"}
    write_report(gait_and_export, tmp_path)  # its own files are replaced on a second run


def test_a_foreign_file_stops_the_report_before_any_work(tmp_path, monkeypatch) -> None:
    foreign = tmp_path / "export" / "Makefile"
    foreign.parent.mkdir()
    foreign.write_text("all:\n\techo mine\n")
    monkeypatch.setattr(pipeline, "run_report", lambda *a, **k: pytest.fail("pipeline ran"))
    assert cli.main(["report", "--out", str(tmp_path)]) == 2
    assert foreign.read_text() == "all:\n\techo mine\n"
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["Makefile", "export"]


def test_a_foreign_figure_is_refused(tmp_path) -> None:
    (tmp_path / "figures").mkdir()
    (tmp_path / "figures" / "holiday.png").write_bytes(b"\x89PNG not quadcrawl's")
    with pytest.raises(QuadcrawlError, match=r"holiday\.png"):
        pipeline.check_targets(tmp_path, [])


def test_a_crashing_stage_is_reported_with_its_error(design, monkeypatch) -> None:
    def broken(_design):
        raise ValueError("the planner broke")

    monkeypatch.setattr(pipeline, "gait_stage", broken)
    lines: list[str] = []
    result = run_report(design, stages=("gait",), progress=lines.append)
    (stage,) = result.stages
    assert stage.status is Status.ERROR and "the planner broke" in stage.verdict
    assert result.exit_code == 1 and not result.passed
    assert any("ERROR" in line for line in lines)
    page = result.files()["index.html"].decode()
    assert "the planner broke" in page and 'class="badge error"' in page


def test_an_infeasible_gait_fails_and_sets_the_exit_code(tmp_path) -> None:
    design_file = tmp_path / "fast.toml"
    design_file.write_text("[gait]\nperiod_s = 1.0\n")
    out = tmp_path / "out"
    assert cli.main(["report", "--design", str(design_file), "--out", str(out),
                     "--stages", "gait"]) == 1
    summary = json.loads((out / "report.json").read_text())
    assert summary["stages"]["gait"]["status"] == "failed"
    assert summary["stages"]["gait"]["findings"]


def test_the_hydraulics_stage_fails_a_supply_hydraulics_fails(tmp_path) -> None:
    """No pump and no accumulator: ``hydraulics`` says NOT WITHIN LIMITS, so must the page."""
    design_file = tmp_path / "p0.toml"
    design_file.write_text("[hydraulics]\npump_flow_l_min = 0\n")
    assert cli.main(["hydraulics", "--design", str(design_file), "--no-figures",
                     "--out", str(tmp_path / "h")]) == 1
    out = tmp_path / "out"
    assert cli.main(["report", "--design", str(design_file), "--out", str(out),
                     "--stages", "hydraulics"]) == 1
    stage = json.loads((out / "report.json").read_text())["stages"]["hydraulics"]
    assert stage["status"] == "failed"
    assert "hydraulics.pump_flow_l_min = 0" in json.dumps(stage)


def test_unknown_stage_is_a_usage_error(tmp_path, capsys) -> None:
    assert cli.main(["report", "--out", str(tmp_path), "--stages", "gait,dance"]) == 2
    assert "dance" in capsys.readouterr().err


def _fake_margins(static_no_sway: float, static_sway: float | None):
    def order(design, sequence, compare=False):
        def summary(value):
            return {"min_static_margin_m": value, "min_longitudinal_margin_m": value,
                    "min_energy_margin_m": value / 100, "critical_time_s": 0.5,
                    "critical_event": "LF touch-down"}

        png = b"\x89PNG fake"
        return {"no_sway": summary(static_no_sway),
                "with_sway": None if static_sway is None else summary(static_sway),
                "sway_error": None if static_sway is not None else "triangle too small",
                "figures": {"cycle": png, "top": png, "sway": png}}
    return order


class _Study:
    rows = ()

    def csv(self):
        return f"# {MARKER}\n"


@pytest.mark.parametrize(("sway", "no_sway", "with_sway", "status"), [
    (False, 0.004, 0.05, Status.PASSED),   # fixed body: any positive margin
    (False, -0.001, 0.05, Status.FAILED),
    (True, 0.004, 0.05, Status.PASSED),    # sway asked for: the required 50 mm
    (True, 0.004, 0.049, Status.FAILED),
    (True, 0.004, None, Status.FAILED),    # no sway exists
])
def test_margins_verdict_is_on_the_design_as_configured(monkeypatch, sway, no_sway, with_sway,
                                                        status) -> None:
    from quadcrawl.reports import margins_figures
    from quadcrawl.stability import sequence_study

    monkeypatch.setattr(check_stages, "_order_margins", _fake_margins(no_sway, with_sway))
    monkeypatch.setattr(sequence_study, "sequence_study", lambda design, rate: _Study())
    monkeypatch.setattr(margins_figures, "study_figure", lambda study, required: b"png")
    design = load_design(None, overrides={"stability.sway": sway})
    result = pipeline.margins_stage(design)
    assert result.status is status, result.verdict


def test_margins_compare_the_paper_order_with_the_recommended_one(design) -> None:
    assert check_stages._orders(design)[0][2] == PAPER_SEQUENCE
    assert check_stages._orders(design)[1][2] == tuple(design.gait.sequence)
    paper_walker = load_design(None, overrides={"gait.sequence": list(PAPER_SEQUENCE)})
    assert check_stages._orders(paper_walker)[1][1] == "McGhee-Frank"


def test_crossing_duration_takes_the_hind_feet_past_the_last_hump(design) -> None:
    from quadcrawl.simulation.terrain import load_terrain

    terrain = load_terrain(pipeline.TERRAIN)
    seconds = pipeline.crossing_duration(design, terrain)
    hind = min(design.hips.of(leg)[0] for leg in ("LB", "RB")) + design.gait.foot_x
    travelled = seconds * design.gait.body_speed
    assert hind + travelled >= terrain.extent()[1] + design.gait.step_length - 1e-9
    assert seconds < 60.0  # stays a short run


def test_inline_markup_is_escaped() -> None:
    text = page.inline_html("a <script>x</script> `<b>` **bold** [link](report.json)")
    assert "<script>" not in text and "&lt;script&gt;" in text
    assert "<code>&lt;b&gt;</code>" in text and "<strong>bold</strong>" in text
    assert '<a href="report.json">link</a>' in text


def test_markdown_and_html_render_the_same_table() -> None:
    sections = [page.Section("S", (page.Table(("a", "b|c"), (("1", "2"),), numeric=(1,)),),
                              "passed", "s")]
    markdown = page.markdown("T", sections, "<!-- h -->")
    assert "| a | b\\|c |" in markdown and "|---|---:|" in markdown and "[PASSED]" in markdown
    html = page.html("T", sections, "<!-- h -->")
    assert "<td class=num>2</td>" in html and 'href="#s"' in html


@pytest.mark.slow
def test_simulation_stage_runs_both_controllers(design) -> None:
    result = pipeline.simulation_stage(design, duration=2.0)
    assert result.status in (Status.PASSED, Status.FAILED), result.verdict
    assert set(result.summary["runs"]) == {"none", "fpfc"}
    names = [b.name for b in result.blocks if isinstance(b, page.Figure)]
    assert names == ["simulation_pitch.png", "simulation_roll.png", "simulation_frames.png",
                     "simulation_ramp_pitch.png", "simulation_stairs_pitch.png"]
    assert set(result.summary["terrains"]) == {"ramp", "stairs"}


@pytest.mark.slow
def test_the_whole_report_from_the_command_line(tmp_path, capsys) -> None:
    code = cli.main(["report", "--out", str(tmp_path), "--duration", "3"])
    captured = capsys.readouterr()
    summary = json.loads((tmp_path / "report.json").read_text())
    statuses = {k: v["status"] for k, v in summary["stages"].items()}
    assert list(statuses) == ["derive", "gait", "margins", "hydraulics", "export",
                             "simulation"]
    assert code == (0 if all(s == "passed" for s in statuses.values()) else 1)
    assert f"[{len(STAGES)}/{len(STAGES)}] simulation" in captured.err
    assert (tmp_path / "derive" / "equations.tex").is_file()
    assert statuses["derive"] == "passed" and statuses["gait"] == "passed"


def test_the_margins_section_gives_the_stop_margin_and_its_cost() -> None:
    def costs(stop, amplitude):
        return {"min_static_margin_m": 0.0501, "min_zmp_margin_m": 0.07,
                "min_stop_margin_m": stop, "sway_amplitude_m": amplitude,
                "peak_sway_speed_m_s": 0.25}

    summary = {"min_stop_margin_m": -0.0084, "required_margin_m": 0.05,
               "braking_time_s": 0.3, "stoppable": False,
               "stop_constraint": {"plain": costs(-0.0084, [0.029, 0.058]),
                                   "stoppable": costs(0.0501, [0.035, 0.061]),
                                   "error": None}}
    blocks = check_stages._stop_blocks(summary)
    assert "-8.4 mm (outside it)" in blocks[0].text
    table = blocks[-1]
    assert table.rows[0][0].startswith("plain") and table.rows[1][1] == "35 x 61 mm"
    assert table.rows[1][-1] == "50.1 mm"
    failed = {**summary, "stop_constraint": {"plain": summary["stop_constraint"]["plain"],
                                             "stoppable": None, "error": "too small"}}
    assert check_stages._stop_blocks(failed)[-1].rows[1][-1] == "too small"
    assert check_stages._stop_blocks({"required_margin_m": 0.05}) == []
    assert table.rows[0][0] == "plain (static margin only)"
    zmp = check_stages._stop_blocks({**summary, "judged_margin": "zmp"})[-1]
    assert zmp.rows[0][0] == "plain (ZMP margin only)"  # --zmp: the plain sway keeps the ZMP's
