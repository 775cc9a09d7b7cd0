"""The pump curve of a sweep report: every check of the rule can fail a point, and the
smallest pump within bounds is named (synthetic results of a known shape)."""

from __future__ import annotations

import json

from quadcrawl.design import load_design
from quadcrawl.hydraulics.recommend import static_pressure
from quadcrawl.hydraulics.sizing import size_hydraulics
from quadcrawl.reports.pump_curve import PUMP_FIGURE, TRACKING_RMS_LIMIT, WALKED_FRACTION
from quadcrawl.reports.sweep import report_targets, sweep_report, write_sweep_report
from quadcrawl.schema import toml_text
from quadcrawl.studies.spec import load_study
from quadcrawl.studies.sweep import run_sweep

HERE = "test_sweep_pump"  # this module, importable by the workers
DURATION = 2.0
#: The reference robot's body speed [m/s] and static pressure [Pa], as the report sizes them.
_SIZING = size_hydraulics(load_design(None))
SPEED = float(_SIZING.summary()["body_speed_m_s"])
STATIC = static_pressure(_SIZING)[0]

#: (accumulator [l], pump [l/min]) -> the check the runner makes fail there (None: passes).
FAILS = {(0.0, 4.0): "no fall", (0.0, 8.0): "supply", (0.0, 12.0): "tracking",
         (0.0, 16.0): None,
         (1.0, 4.0): "walked", (1.0, 8.0): None, (1.0, 12.0): "tilt", (1.0, 16.0): None}


def pump_runner(spec):
    """Metrics that fail exactly the check of :data:`FAILS` at each point, just beyond it."""
    overrides = dict(spec.overrides)
    point = (float(overrides.get("hydraulics.accumulator_volume_l", 1.0)),
             float(overrides["hydraulics.pump_flow_l_min"]))
    fails = FAILS[point]
    planned = SPEED * spec.duration
    return {
        "peak_pitch_deg": 0.5, "peak_roll_deg": 1.6 if fails == "tilt" else 1.4,
        "fell": fails == "no fall",
        "distance_m": planned * (WALKED_FRACTION - 0.01 if fails == "walked" else 0.95),
        "min_supply_pressure_pa": STATIC * (0.98 if fails == "supply" else 3.0),
        "mean_pump_flow_l_min": point[1],
        "tracking_rms_m": TRACKING_RMS_LIMIT * (1.02 if fails == "tracking" else 0.3),
    }


def _study(tmp_path, parameters):
    data = {"name": "pump test", "duration_s": DURATION, "controllers": ["fpfc"],
            "terrain": "flat", "servo": "valve", "tilt_limit_deg": 1.5,
            "metrics": ["peak_pitch_deg", "peak_roll_deg", "fell", "distance_m",
                        "min_supply_pressure_pa", "mean_pump_flow_l_min", "tracking_rms_m"],
            "parameters": parameters}
    path = tmp_path / "pump.toml"
    path.write_text(toml_text(data))
    return load_study(path)


def test_every_check_bites_and_the_smallest_pump_is_named(tmp_path):
    study = _study(tmp_path, {"hydraulics.pump_flow_l_min": [4.0, 8.0, 12.0, 16.0],
                              "hydraulics.accumulator_volume_l": [0.0, 1.0]})
    assert PUMP_FIGURE in report_targets(study)
    out = tmp_path / "out"
    run_sweep(study, out, workers=1, runner=f"{HERE}:pump_runner")
    report = sweep_report(study, out)
    written = {p.name for p in write_sweep_report(report, out)}
    pump = report.summary["pump"]
    for point in pump["points"]:
        fails = FAILS[(point["accumulator_volume_l"], point["pump_flow_l_min"])]
        assert point["failed_checks"] == ([] if fails is None else [fails]), point
        assert point["within_bounds"] is (fails is None)
        assert point["not_checked"] == []
    assert pump["smallest_pump_l_min"] == 8.0 and pump["with_accumulator_l"] == 1.0
    lines = {line["accumulator_volume_l"]: line for line in pump["lines"]}
    assert lines[0.0]["smallest_pump_l_min"] == 16.0 and lines[0.0]["larger_failing_l_min"] == []
    assert lines[1.0]["smallest_pump_l_min"] == 8.0
    assert lines[1.0]["larger_failing_l_min"] == [12.0]
    text = (out / "report.md").read_text()
    assert "**Smallest pump within bounds: 8 l/min**" in text
    assert "an accumulator of 1 l" in text and "12 l/min fail: not monotone" in text
    assert f"![pump curve]({PUMP_FIGURE})" in text and PUMP_FIGURE in written
    assert (out / PUMP_FIGURE).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert json.loads((out / "summary.json").read_text())["pump"]["smallest_pump_l_min"] == 8.0


def test_pump_axis_alone_uses_the_designs_accumulator(tmp_path):
    study = _study(tmp_path, {"hydraulics.pump_flow_l_min": [4.0, 8.0, 12.0]})
    out = tmp_path / "out"
    run_sweep(study, out, workers=1, runner=f"{HERE}:pump_runner")
    pump = sweep_report(study, out).summary["pump"]
    assert [line["accumulator_volume_l"] for line in pump["lines"]] == [1.0]  # the reference's
    assert pump["smallest_pump_l_min"] == 8.0


def test_no_pump_within_bounds_is_said(tmp_path):
    study = _study(tmp_path, {"hydraulics.pump_flow_l_min": [4.0],
                              "hydraulics.accumulator_volume_l": [0.0, 1.0]})
    out = tmp_path / "out"
    run_sweep(study, out, workers=1, runner=f"{HERE}:pump_runner")
    report = sweep_report(study, out)
    assert report.summary["pump"]["smallest_pump_l_min"] is None
    assert "**No pump of the study stays within bounds**" in report.files["report.md"].decode()


def test_a_study_without_a_pump_axis_has_no_pump_section(tmp_path):
    study = _study(tmp_path, {"hydraulics.accumulator_volume_l": [0.0, 1.0]})
    assert PUMP_FIGURE not in report_targets(study)


def test_random_pump_draws_get_a_curve_too(tmp_path):
    _study(tmp_path, {"hydraulics.pump_flow_l_min": {"uniform": [4.0, 30.0]}})
    study = load_study(_samples(tmp_path, 6))  # six seeded draws of the pump
    out = tmp_path / "out"
    run_sweep(study, out, workers=1, runner="synthetic")
    report = sweep_report(study, out)
    pump = report.summary["pump"]
    assert len(pump["points"]) == 6 and PUMP_FIGURE in report.files
    passing = [p["pump_flow_l_min"] for p in pump["points"] if p["within_bounds"]]
    assert pump["smallest_pump_l_min"] == (min(passing) if passing else None)
    for point in pump["points"]:  # the synthetic runner's tilt is made up, the rest kept
        assert point["not_checked"] == []


def _samples(tmp_path, samples):
    path = tmp_path / "pump.toml"
    text = path.read_text()
    path.write_text(f"samples = {samples}\n" + text)
    return path


def test_a_single_valued_axis_is_a_setting_not_a_parameter(tmp_path):
    # Before, the top-level servo = "valve" was listed as `hydraulics.servo: grid "valve"`,
    # drawn as effect_hydraulics_servo.png and given a column among the best parameters.
    study = _study(tmp_path, {"hydraulics.pump_flow_l_min": [8.0, 16.0],
                              "hydraulics.accumulator_volume_l": [1.0]})
    targets = report_targets(study)
    assert "effect_hydraulics_servo.png" not in targets
    assert "effect_hydraulics_accumulator_volume_l.png" not in targets
    out = tmp_path / "out"
    run_sweep(study, out, workers=1, runner=f"{HERE}:pump_runner")
    report = sweep_report(study, out)
    write_sweep_report(report, out)
    assert not any(n.startswith("effect_hydraulics_servo") for n in report.files)
    assert "effect_hydraulics_pump_flow_l_min.png" in report.files
    text = (out / "report.md").read_text()
    assert "hydraulics.servo`: grid" not in text
    assert "Settings of the study" in text and '- `hydraulics.servo` = "valve"' in text
    best = text.split("## Best parameters found")[1].split("##")[0]
    header = next(line for line in best.splitlines() if line.startswith("|"))
    assert "servo" not in header and "accumulator" not in header and "pump_flow" in header
    assert report.summary["settings"] == {"hydraulics.servo": "valve",
                                          "hydraulics.accumulator_volume_l": 1.0}
