import dataclasses
import math

import numpy as np
import pytest
import sympy
from hypothesis import given
from hypothesis import strategies as st

from quadcrawl.design import LegGeometry
from quadcrawl.errors import WorkspaceError
from quadcrawl.kinematics import casadi_functions as cf
from quadcrawl.kinematics import (
    cylinder_forces,
    cylinder_rates,
    cylinder_speeds,
    fk_jacobian,
    foot_force,
    forward_kinematics,
    ik_jacobian,
    inverse_kinematics,
)
from quadcrawl.kinematics.equations import FORWARD, evaluate
from quadcrawl.kinematics.workspace import gait_box
from quadcrawl.mathbackend.backend import NUMPY


def reachable_foot(leg: LegGeometry, theta_sw, theta, alpha):
    """A foot tip built from link angles with eqs 23-25 only (independent of eqs 1-14)."""
    values = evaluate(FORWARD[-6:], NUMPY, {**leg.as_dict(), "theta_sw": theta_sw,
                                             "theta": theta, "alpha": alpha})
    return np.array([values["x_p"], values["y_p"], values["z_p"]])


angles = st.tuples(
    st.floats(-0.4, 0.4),                       # theta_sw [rad]
    st.floats(math.radians(60), math.radians(120)),  # theta [rad]
    st.floats(math.radians(15), math.radians(70)),   # alpha [rad]
)


@st.composite
def geometries(draw):
    """Random valid leg geometries (lengths positive, mounts at plausible angles)."""
    length = st.floats(0.05, 0.6)
    return LegGeometry(
        L=draw(st.floats(0.1, 0.4)), L_ft=draw(st.floats(0.0, 0.1).filter(lambda v: v > 0)),
        D_h=draw(length), D_up=draw(length), D_dn=draw(length), D_up_s=draw(length),
        D_dn_s=draw(length),
        lambda_l=draw(st.floats(0.5, 2.5)), lambda_s=draw(st.floats(-0.5, 0.8)),
        lambda_up=draw(st.floats(0.2, 1.2)), lambda_dn=draw(st.floats(-0.5, 0.8)),
        lambda_up_s=draw(st.floats(0.3, 1.3)), lambda_dn_s=draw(st.floats(0.1, 1.0)),
    )


def test_reference_point_by_hand(design):
    """Eqs 1-14 evaluated by hand for one point."""
    leg = design.leg
    x, y, z = 0.1, 0.05, 0.8
    theta_sw = -math.atan(y / z)
    zs = math.hypot(y, z)
    lp = math.hypot(x, zs) - leg.L_ft
    theta = math.pi / 2 - math.atan(x / zs)
    alpha = math.acos(lp / (4 * leg.L))
    beta_up = math.pi - (leg.lambda_l - (theta - alpha)) - leg.lambda_up
    beta_dn = math.pi + leg.lambda_s - (theta + alpha) + leg.lambda_dn
    beta_sw = leg.lambda_up_s + leg.lambda_dn_s - theta_sw
    expected = [
        math.sqrt(leg.D_up**2 + leg.D_h**2 - 2 * leg.D_up * leg.D_h * math.cos(beta_up)),
        math.sqrt(leg.D_dn**2 + leg.D_h**2 - 2 * leg.D_dn * leg.D_h * math.cos(beta_dn)),
        math.sqrt(leg.D_dn_s**2 + leg.D_up_s**2
                  - 2 * leg.D_dn_s * leg.D_up_s * math.cos(beta_sw)),
    ]
    np.testing.assert_allclose(inverse_kinematics(leg, [x, y, z]), expected, rtol=0, atol=1e-15)


@given(st.lists(angles, min_size=1, max_size=50))
def test_round_trip_reference_robot(design, samples):
    leg = design.leg
    feet = np.array([reachable_foot(leg, *a) for a in samples])
    back = forward_kinematics(leg, inverse_kinematics(leg, feet))
    assert np.abs(back - feet).max() < 1e-9


def test_round_trip_thousands_of_points(design):
    rng = np.random.default_rng(7)
    box = gait_box(design, 0.44, 0.3)
    lo, hi = box.min(axis=0) - np.array([0, 0.12, 0]), box.max(axis=0) + np.array([0, 0.12, 0.05])
    feet = rng.uniform(lo, hi, size=(5000, 3))
    lengths = inverse_kinematics(design.leg, feet, design.cylinders)
    assert np.abs(forward_kinematics(design.leg, lengths, design.cylinders) - feet).max() < 1e-9


@given(geometries(), angles)
def test_round_trip_random_geometries(leg, a):
    foot = reachable_foot(leg, *a)
    try:
        lengths = inverse_kinematics(leg, foot)
    except WorkspaceError as error:  # a random geometry may put beta outside (0, pi), or
        # so near 0 that the cylinder's length no longer inverts (a flat mount triangle)
        assert error.condition.startswith("beta_") or "mount triangle" in error.condition
        return
    assert np.abs(forward_kinematics(leg, lengths) - foot).max() < 1e-9


def test_batch_shapes(design):
    feet = np.tile([0.05, 0.02, 0.82], (2, 5, 1))
    lengths = inverse_kinematics(design.leg, feet)
    assert lengths.shape == (2, 5, 3)
    assert forward_kinematics(design.leg, lengths).shape == (2, 5, 3)
    assert ik_jacobian(design.leg, feet).shape == (2, 5, 3, 3)


def test_casadi_and_sympy_agree_with_numpy(design):
    from quadcrawl.kinematics.symbolic import GEOMETRY, closed_form_ik, symbol

    leg = design.leg
    rng = np.random.default_rng(3)
    feet = rng.uniform([-0.15, -0.1, 0.7], [0.15, 0.1, 0.88], size=(200, 3))
    numpy_ik = inverse_kinematics(leg, feet)
    ik, fk = cf.ik_function(leg), cf.fk_function(leg)
    casadi_ik = np.asarray(ik.map(len(feet))(feet.T)).T
    assert np.abs(casadi_ik - numpy_ik).max() < 1e-12
    casadi_fk = np.asarray(fk.map(len(feet))(numpy_ik.T)).T
    assert np.abs(casadi_fk - forward_kinematics(leg, numpy_ik)).max() < 1e-12
    args = [symbol(n) for n in (*GEOMETRY, "x_p", "y_p", "z_p")]
    lambdas = [sympy.lambdify(args, expr, "mpmath") for expr in closed_form_ik()]
    values = [getattr(leg, n) for n in GEOMETRY]
    for foot, expected in zip(feet[:20], numpy_ik[:20], strict=True):
        got = [float(f(*values, *foot)) for f in lambdas]
        assert np.abs(np.array(got) - expected).max() < 1e-12


def test_jacobians_match_finite_differences(design):
    leg = design.leg
    rng = np.random.default_rng(11)
    feet = rng.uniform([-0.15, -0.1, 0.7], [0.15, 0.1, 0.88], size=(50, 3))
    jac = ik_jacobian(leg, feet)
    h = 1e-6
    for k in range(3):
        step = np.zeros(3)
        step[k] = h
        fd = (inverse_kinematics(leg, feet + step) - inverse_kinematics(leg, feet - step)) / (2 * h)
        assert np.abs(fd - jac[:, :, k]).max() < 1e-8
    lengths = inverse_kinematics(leg, feet)
    inverse = fk_jacobian(leg, lengths)
    assert np.abs(inverse @ jac - np.eye(3)).max() < 1e-10


def test_factored_symbolic_jacobian_matches_casadi(design):
    from quadcrawl.kinematics.leg import inverse_solution
    from quadcrawl.kinematics.symbolic import GEOMETRY, JOINTS, factored_jacobians, symbol

    g, d = factored_jacobians()
    args = [symbol(n) for n in (*GEOMETRY, *JOINTS)]
    g_of = sympy.lambdify(args, g, "numpy")
    d_of = sympy.lambdify(args, d, "numpy")
    leg = design.leg
    foot = np.array([0.08, -0.04, 0.8])
    sol = inverse_solution(leg, foot)
    q = [float(sol[n][0]) for n in JOINTS]
    values = [*[getattr(leg, n) for n in GEOMETRY], *q]
    got = np.asarray(d_of(*values), dtype=float) @ np.linalg.inv(np.asarray(g_of(*values)))
    assert np.abs(got - ik_jacobian(leg, foot)).max() < 1e-12


def test_rates_and_static_force_map(design):
    leg = design.leg
    foot = np.array([0.05, 0.03, 0.8])
    v = np.array([0.3, -0.1, 0.2])
    a = np.array([1.0, 2.0, -3.0])
    _, speeds, accels = cylinder_rates(leg, foot[None], v[None], a[None])
    np.testing.assert_allclose(speeds[0], cylinder_speeds(leg, foot, v), atol=1e-14)
    h = 1e-4
    c = [inverse_kinematics(leg, foot + v * t + 0.5 * a * t * t) for t in (-h, 0.0, h)]
    np.testing.assert_allclose(accels[0], (c[0] - 2 * c[1] + c[2]) / h**2, atol=1e-6)
    rod = np.array([1000.0, -2000.0, 500.0])
    force = foot_force(leg, foot, rod)
    # virtual work: f . d(cy) == F . dp for any small dp
    dp = np.array([1e-3, -2e-3, 0.5e-3])
    assert math.isclose(rod @ (ik_jacobian(leg, foot) @ dp), force @ dp, rel_tol=1e-12)
    np.testing.assert_allclose(cylinder_forces(leg, foot, force), rod, rtol=1e-10)


@pytest.mark.parametrize(
    ("foot", "condition"),
    [
        ([0.0, 0.0, 1.2], "L_p' < 4 L"),
        ([0.0, 0.0, 0.04], "L_p' > 0"),
        ([0.0, 0.0, -0.8], "z_p > 0"),
    ],
)
def test_workspace_errors_name_the_condition(design, foot, condition):
    with pytest.raises(WorkspaceError) as info:
        inverse_kinematics(design.leg, foot)
    assert info.value.condition.startswith(condition)
    assert info.value.excess > 0
    assert "violated by" in str(info.value)


def test_excess_is_measured(design):
    with pytest.raises(WorkspaceError) as info:
        inverse_kinematics(design.leg, [0.0, 0.0, 1.2])
    # L_p' = 1.2 - 0.05 = 1.15 m against 4 L = 1.0 m
    assert info.value.excess == pytest.approx(0.15, abs=1e-12)


def test_beta_outside_zero_pi(design):
    leg = dataclasses.replace(design.leg, lambda_up=math.radians(-60.0))
    with pytest.raises(WorkspaceError, match=r"beta_up < pi \(eq 9\)"):
        inverse_kinematics(leg, [0.0, 0.0, 0.85])


def test_strokes_and_batch_index(design):
    feet = np.array([[0.0, 0.0, 0.85], [0.0, 0.0, 0.85], [0.0, 0.4, 0.7]])
    inverse_kinematics(design.leg, feet)  # no strokes given: reachable
    with pytest.raises(WorkspaceError) as info:
        inverse_kinematics(design.leg, feet, design.cylinders)
    assert info.value.index == 2
    assert info.value.condition.startswith("cy_sw <= 0.31 m (stroke max)")
    assert info.value.excess == pytest.approx(0.31194061 - 0.31, abs=1e-8)
    with pytest.raises(WorkspaceError, match="stroke min"):
        forward_kinematics(design.leg, [0.2, 0.4, 0.27], design.cylinders)


def test_fk_rejects_lengths_that_cannot_close_a_triangle(design):
    with pytest.raises(WorkspaceError, match=r"cy_up < D_up \+ D_h"):
        forward_kinematics(design.leg, [0.6, 0.4, 0.27])


@pytest.mark.parametrize("bad", [[np.nan, 0, 0.8], [0, np.inf, 0.8]])
def test_no_nan_in_no_nan_out(design, bad):
    with pytest.raises(WorkspaceError, match="must be finite"):
        inverse_kinematics(design.leg, bad)
    with pytest.raises(WorkspaceError, match="must be finite"):
        forward_kinematics(design.leg, bad)


def test_wrong_shape(design):
    with pytest.raises(WorkspaceError, match=r"shape \(\.\.\., 3\)"):
        inverse_kinematics(design.leg, [0.1, 0.2])


@given(st.lists(st.floats(-3, 3), min_size=3, max_size=3))
def test_never_nan(design, foot):
    try:
        lengths = inverse_kinematics(design.leg, foot)
    except WorkspaceError:
        return
    assert np.isfinite(lengths).all()


@pytest.mark.parametrize("foot, words", [
    ([0.0, 0.0, 0.0], "violated (the value is on its limit)"),  # was "violated by -0 m"
    ([1e300, 0.0, 1.0], "violated by an amount too large to compute"),  # was "by inf m"
    ([float("inf"), 0.0, 1.0], "must be finite violated (got"),  # was "violated by nan"
])
def test_workspace_errors_never_print_nan_inf_or_minus_zero(design, foot, words):
    from quadcrawl.errors import WorkspaceError
    from quadcrawl.kinematics.mirror import LegKinematics

    with pytest.raises(WorkspaceError) as info:
        LegKinematics.of(design, "RF").ik(foot)
    message = str(info.value).replace("[inf, ", "[")  # the input itself is quoted
    assert words in message, message
    for word in (" nan", " inf", "-0 "):
        assert word not in message, message


def test_violation_text():
    from quadcrawl.errors import violation_text

    assert violation_text(0.05, "m") == " by 0.05 m"
    assert violation_text(-0.0, "m") == " (the value is on its limit)"
    assert violation_text(float("nan"), "m") == ""
    assert violation_text(float(np.finfo(float).max), "m", ".4g") == (
        " by an amount too large to compute")
