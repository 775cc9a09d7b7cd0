"""Issue 24.6: the Python API checks its arguments at the boundary."""

from __future__ import annotations

import numpy as np
import pytest

import quadcrawl
from quadcrawl.errors import ArgumentError


@pytest.fixture(scope="module")
def robot():
    return quadcrawl.load_design()


@pytest.mark.parametrize("call, name", [
    (lambda d: quadcrawl.inverse_kinematics(d, "abc"), "foot"),
    (lambda d: quadcrawl.inverse_kinematics(d, [[0, 0, 1.0], [0, 0]]), "foot"),
    (lambda d: quadcrawl.inverse_kinematics(None, [0, 0, 1.0]), "design"),
    (lambda d: quadcrawl.forward_kinematics(d, None), "lengths"),
    (lambda d: quadcrawl.load_design(123), "path"),
    (lambda d: quadcrawl.load_design(overrides={1: 2}), "overrides"),
    (lambda d: quadcrawl.write_urdf(d, None), "out"),
    (lambda d: quadcrawl.export_controller(d, None), "out"),
    (lambda d: quadcrawl.crawl_gait(d, period="4"), "period"),
    (lambda d: quadcrawl.crawl_gait(d, sway="no"), "sway"),
    (lambda d: quadcrawl.simulate(d, "flat", seed=1.5), "seed"),
    (lambda d: quadcrawl.simulate(d, "flat", duration="2"), "duration"),
    (lambda d: quadcrawl.simulate(d, "flat", frames=True), "frames"),
    (lambda d: quadcrawl.plan_gait(d, rate=None), "rate"),
    (lambda d: quadcrawl.optimize(d, vary="bore"), "vary"),
    (lambda d: quadcrawl.report(d, 42), "out"),
])
def test_wrong_types_are_type_errors_naming_the_parameter(robot, call, name):
    with pytest.raises(TypeError, match=f"`{name}`"):
        call(robot)


def test_an_override_key_not_a_string_is_named():
    """``{1: 2}`` used to fail deep in the loader ('int' object has no attribute 'split')."""
    with pytest.raises(TypeError, match=r"`overrides`: key 1: expected a dotted key"):
        quadcrawl.load_design(overrides={"payload.mass": 150.0, 1: 2})


@pytest.mark.parametrize("call, name", [
    (lambda d: quadcrawl.simulate(d, "flat", frames=-1), "frames"),
    # the command line refuses --seed on such a terrain; the API ignored it
    (lambda d: quadcrawl.simulate(d, "flat", "fpfc", 1.0, seed=3), "seed"),
    (lambda d: quadcrawl.simulate(d, "flat", frames=10**9), "frames"),
    (lambda d: quadcrawl.simulate(d, "flat", duration=float("nan")), "duration"),
    (lambda d: quadcrawl.report(d, ""), "out"),
    (lambda d: quadcrawl.write_urdf(d, ""), "out"),
    (lambda d: quadcrawl.optimize(d, vary=[]), "vary"),
    (lambda d: quadcrawl.plan_gait(d, rate=1e9), "rate"),
    (lambda d: quadcrawl.margins(d, rate=0), "rate"),
    # lengths take the command line's +-100 m (--step-length, --start, --foot): 1e300
    # used to overflow deep in the support polygon (OverflowError)
    (lambda d: quadcrawl.crawl_gait(d, step_length=1e300), "step_length"),
    (lambda d: quadcrawl.crawl_gait(d, sway=False, step_height=1e300), "step_height"),
    (lambda d: quadcrawl.trajectory(d, sway=False, step_length=-1e3), "step_length"),
    (lambda d: quadcrawl.crawl_gait(d, duty_factor=float("inf")), "duty_factor"),
    # the design file's bound (gait.step_height > 0), which crawl_gait accepted at 0
    (lambda d: quadcrawl.crawl_gait(d, sway=False, step_height=0), "step_height"),
    (lambda d: quadcrawl.bezier(1e300, 1.0, delta=0.1), "start"),
    (lambda d: quadcrawl.bezier(0.0, 1.0, delta=1e300), "delta"),
    (lambda d: quadcrawl.bezier(0.0, 1.0, height=-1e3), "height"),
    (lambda d: quadcrawl.inverse_kinematics(d, [1e300, 0.0, 1.0]), "foot"),
    (lambda d: quadcrawl.inverse_kinematics(d, [[0, 0, 1.0], [0, float("inf"), 1.0]]),
     "foot"),
    (lambda d: quadcrawl.forward_kinematics(d, [float("nan"), 0.3, 0.3]), "lengths"),
    # the parameter, not the design file ("m.toml: unknown leg 'lb'"); --leg refuses it too
    (lambda d: quadcrawl.inverse_kinematics(d, [0.0, 0.0, 1.0], leg="lb"), "leg"),
    (lambda d: quadcrawl.forward_kinematics(d, [0.3, 0.3, 0.3], leg="XX"), "leg"),
])
def test_values_outside_the_command_lines_bounds_are_refused(robot, call, name, tmp_path,
                                                             monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ArgumentError, match=f"`{name}"):
        call(robot)
    assert list(tmp_path.iterdir()) == []  # report(out='') wrote nothing here


def test_numpy_scalars_and_0d_arrays_are_numbers(robot):
    foot = np.array([np.float32(0.0), np.int64(0), np.float64(1.0)])
    lengths = quadcrawl.inverse_kinematics(robot, foot)
    assert np.allclose(quadcrawl.forward_kinematics(robot, lengths), foot, atol=1e-9)
    plan = quadcrawl.plan_gait(robot, quadcrawl.crawl_gait(robot, sway=np.bool_(False)),
                               rate=np.int64(150), cycles=np.array(0.5))
    assert plan is not None


def test_the_bounds_are_the_command_lines():
    """Each bound of the API refuses what the command line's type refuses, no more."""
    import argparse

    from quadcrawl import _api
    from quadcrawl.cli import common

    types = {"rate": common.RATE, "margins rate": common.MARGINS_RATE,
             "cycles": common.CYCLES, "duration": common.DURATION, "period": common.PERIOD,
             "length": common.LENGTH, "height": common.STEP_HEIGHT,
             "step": common.STEP_LENGTH}
    for name, parse in types.items():
        low, high = _api.BOUNDS[name]
        assert parse(repr(low)) == low and parse(repr(high)) == high, name
        for outside in (low - abs(low) * 1e-6 - 1e-9, high + abs(high) * 1e-6):
            with pytest.raises(argparse.ArgumentTypeError):
                parse(repr(outside))


def test_leg_names_are_taken_in_any_case_as_the_command_line_takes_them(robot):
    """``--sequence lf,rb,rf,lb`` was accepted, ``crawl_gait(sequence=["lf", ...])`` refused."""
    import argparse

    from quadcrawl.cli import common

    lower = quadcrawl.crawl_gait(robot, sway=False, sequence=["lf", "rb", "Rf", "lB"])
    assert lower.sequence == ("LF", "RB", "RF", "LB") == common.leg_sequence("lf,rb,Rf,lB")
    with pytest.raises(argparse.ArgumentTypeError):
        common.leg_sequence("lf,lf,rf,rb")
    with pytest.raises(quadcrawl.errors.TrajectoryError, match="permutation"):
        quadcrawl.crawl_gait(robot, sway=False, sequence=["lf", "lf", "rf", "rb"])


def test_one_bound_of_the_workers_for_the_command_line_the_api_and_the_sweep(tmp_path):
    """``sweep(workers=)`` took [1, 256], ``--workers`` [1, 1024], run_sweep any N >= 1."""
    import argparse

    from quadcrawl import _api
    from quadcrawl.cli import sweep as sweep_cli
    from quadcrawl.errors import QuadcrawlError
    from quadcrawl.schema import MAX_WORKERS
    from quadcrawl.studies.spec import load_study
    from quadcrawl.studies.sweep import run_sweep

    parser = argparse.ArgumentParser()
    sweep_cli.add_arguments(parser)
    workers = next(a for a in parser._actions if a.dest == "workers").type
    assert workers(str(MAX_WORKERS)) == MAX_WORKERS
    with pytest.raises(argparse.ArgumentTypeError):
        workers(str(MAX_WORKERS + 1))
    assert _api.BOUNDS["workers"] == (1, MAX_WORKERS)
    path = tmp_path / "study.toml"
    path.write_text('duration_s = 1.0\n[parameters]\n"fpfc.delta1" = [0.2]\n')
    with pytest.raises(ArgumentError, match="`workers"):
        quadcrawl.sweep(path, tmp_path / "a", workers=MAX_WORKERS + 1, runner="synthetic")
    with pytest.raises(QuadcrawlError, match=f"`workers={MAX_WORKERS + 1}`"):
        run_sweep(load_study(path), tmp_path / "b", workers=MAX_WORKERS + 1,
                  runner="synthetic")
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
