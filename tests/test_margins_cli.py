"""``quadcrawl margins``: report files, JSON summary, clear errors, nothing overwritten."""

import json

import pytest

from quadcrawl import cli
from quadcrawl.output import MARKER

FAST = ["--rate", "25", "--no-study"]


def _run(capsys, *argv):
    code = cli.main(["margins", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_json_summary_and_files(tmp_path, capsys):
    code, out, _ = _run(capsys, "--out", str(tmp_path), "--json", "--sequence",
                        "LF,LB,RF,RB", "--no-sway", *FAST)
    assert code == 1  # the paper's order without sway leaves the triangle: a verdict
    summary = json.loads(out)
    assert summary["verdict"] == "NOT STABLE" and summary["stable"] is False
    assert summary["headroom_m"] == pytest.approx(summary["min_static_margin_m"]
                                                  - summary["required_margin_m"])
    for key in ("sequence", "sway", "min_static_margin_m", "min_longitudinal_margin_m",
                "min_energy_margin_m", "critical_time_s"):
        assert key in summary
    assert summary["sequence"] == ["LF", "LB", "RF", "RB"] and summary["sway"] is False
    assert summary["min_static_margin_m"] < 0  # the paper's order leaves the triangle
    for name in ("margins.md", "margins.json", "margins_cycle.png", "support_top.png"):
        assert MARKER.encode() in (tmp_path / name).read_bytes()[:512]
    text = (tmp_path / "margins.md").read_text()
    assert "![margins over the cycle](margins_cycle.png)" in text
    assert json.loads((tmp_path / "margins.json").read_text())["critical_time_s"] == \
        summary["critical_time_s"]


def test_sway_and_study(tmp_path, capsys):
    code, out, _ = _run(capsys, "--out", str(tmp_path), "--json", "--sequence", "paper",
                        "--sway", "--rate", "25")
    assert code == 0
    summary = json.loads(out)
    assert summary["sway"] is True
    assert summary["min_static_margin_m"] >= summary["required_margin_m"] - 1e-9
    assert summary["no_sway"]["min_static_margin_m"] < 0
    for name in ("sway.png", "sequence_study.png", "sequence_study.csv"):
        assert (tmp_path / name).exists()
    # a second run replaces its own files
    assert _run(capsys, "--out", str(tmp_path), "--sequence", "paper", *FAST)[0] == 0


def test_foreign_file_is_not_overwritten(tmp_path, capsys):
    (tmp_path / "support_top.png").write_text("my own picture")
    code, _, err = _run(capsys, "--out", str(tmp_path), *FAST)
    assert code == 2 and "refusing to overwrite" in err
    assert (tmp_path / "support_top.png").read_text() == "my own picture"
    assert not (tmp_path / "margins.md").exists()  # nothing written at all


def test_impossible_sway_says_why(tmp_path, capsys):
    design = tmp_path / "robot.toml"
    design.write_text("[stability]\nrequired_margin = 0.4\n")
    code, out, _ = _run(capsys, "--design", str(design), "--out", str(tmp_path / "out"),
                        "--sway", *FAST)
    assert code == 1  # a verdict on the design, not bad input
    assert out.startswith("NOT STABLE: ") and len(out.strip().splitlines()) == 1
    assert "inscribed radius" in out and "required_margin" in out
    code, out, _ = _run(capsys, "--design", str(design), "--out", str(tmp_path / "out"),
                        "--sway", "--json", *FAST)
    data = json.loads(out)
    assert code == 1 and data["verdict"] == "NOT STABLE" and data["stable"] is False


def test_stable_verdict_gives_the_real_headroom(tmp_path, capsys):
    code, out, _ = _run(capsys, "--out", str(tmp_path), "--sway", *FAST)
    assert code == 0
    line = out.strip().splitlines()[-1]
    assert line.startswith("STABLE: worst static margin ")
    assert "over the required 50.0 mm" in line and "would allow up to" in line
    code, out, _ = _run(capsys, "--out", str(tmp_path), "--sway", "--json", *FAST)
    data = json.loads(out)
    assert data["verdict"] == "STABLE" and data["stable"] is True
    assert data["headroom_m"] >= -1e-6
    assert data["sway_bound_m"] > data["min_static_margin_m"]  # more than the sway's target


def test_impossible_sway_numbers_differ():
    from quadcrawl.stability.sway import distinct_lengths

    need, have = distinct_lengths(0.2, 0.19996)
    assert need != have and need == "200.00 mm" and have == "199.96 mm"
    assert distinct_lengths(0.05, 0.03) == ("50 mm", "30 mm")


def test_bad_sequence_is_a_usage_error(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["margins", "--out", str(tmp_path), "--sequence", "LF,LF,RF,RB"])
    assert exit_info.value.code == 2
    assert "permutation" in capsys.readouterr().err


def test_zmp_verdict_judges_the_zmp_margin_and_gives_the_static_one(tmp_path, capsys):
    # --zmp asks the sway to keep the ZMP's margin; the verdict used to judge the static one
    # (NOT STABLE at 21.9 mm on the reference) whatever was asked.
    code, out, err = _run(capsys, "--out", str(tmp_path), "--sway", "--zmp", *FAST)
    line = out.strip().splitlines()[-1]
    assert code == 0, out + err
    assert line.startswith("STABLE: worst ZMP margin ") and "; static margin " in line
    assert "margins: 3/3 steps (done)" in err  # the progress reaches its total (was 3/4)
    text = (tmp_path / "margins.md").read_text()
    assert "The ZMP margin stays at or above the required 50.0 mm." in text
    data = json.loads((tmp_path / "margins.json").read_text())
    assert data["judged_margin"] == "zmp" and data["stable"] is True
    assert data["headroom_m"] == pytest.approx(data["min_zmp_margin_m"]
                                               - data["required_margin_m"])
    assert data["min_static_margin_m"] < data["required_margin_m"]  # not what was kept


def test_verdict_words_a_shortfall_as_below_and_never_shows_minus_zero():
    from quadcrawl.cli.margins import verdict_line

    summary = {"min_static_margin_m": -0.0312, "required_margin_m": 0.05,
               "headroom_m": -0.0812, "stable": False, "sway": False,
               "sway_bound_m": 0.2425, "judged_margin": "static"}
    line = verdict_line(summary)
    assert "81.2 mm below the required 50.0 mm" in line and "-81.2" not in line
    held = dict(summary, min_static_margin_m=0.04999996, headroom_m=-4e-8, stable=True,
                sway=True)
    line = verdict_line(held)
    assert "0.0 mm over the required" in line and "-0.0" not in line
    assert "holds the margin at its target" in line


def test_the_stop_margin_is_printed_beside_the_static_one_with_its_cost(tmp_path, capsys):
    design = tmp_path / "stoppable.toml"
    design.write_text("[stability]\nstoppable = true\n")
    code, out, _ = _run(capsys, "--design", str(design), "--out", str(tmp_path / "text"),
                        *FAST)  # one run (two sway optimisations): its text and its file
    assert code == 0
    summary = json.loads((tmp_path / "text" / "margins.json").read_text())
    required = summary["required_margin_m"]
    assert summary["stoppable"] is True and summary["braking_time_s"] == 0.3
    assert summary["min_stop_margin_m"] >= required - 1e-9
    costs = summary["stop_constraint"]
    assert costs["stoppable"]["min_stop_margin_m"] == summary["min_stop_margin_m"]
    assert costs["plain"]["min_stop_margin_m"] < required - 0.02  # the plain sway cannot stop
    assert costs["plain"]["min_static_margin_m"] >= required - 1e-9
    assert max(costs["stoppable"]["sway_amplitude_m"]) > max(costs["plain"]["sway_amplitude_m"])
    assert all(event["stop_margin_m"] >= required - 1e-9 for event in summary["events"])
    line = next(line for line in out.splitlines() if line.startswith("stop margin"))
    assert f"{1e3 * summary['min_stop_margin_m']:.1f} mm beside the static" in line
    assert "stoppable sway is" in line and "the plain one" in line
    text = (tmp_path / "text" / "margins.md").read_text()
    assert "What the stop constraint costs" in text and "| stoppable (and the stop's) |" in text


def test_a_plain_sway_says_it_cannot_stop_within_the_margin(tmp_path, capsys):
    code, out, _ = _run(capsys, "--out", str(tmp_path), *FAST)
    assert code == 0  # the verdict stays the static margin's
    line = next(line for line in out.splitlines() if line.startswith("stop margin"))
    assert "(plain sway, required 50.0 mm)" in line
    assert "stability.stoppable = true makes the design's sway keep it" in line
