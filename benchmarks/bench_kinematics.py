"""Time the leg IK and FK: NumPy batch path per point, CasADi function per call.

Run by hand: ``python benchmarks/bench_kinematics.py``. Prints one line per case.
"""

from __future__ import annotations

import timeit

import numpy as np

from quadcrawl.design import load_design
from quadcrawl.kinematics import casadi_functions as cf
from quadcrawl.kinematics import forward_kinematics, ik_jacobian, inverse_kinematics


def best(statement, number: int, repeat: int = 7) -> float:
    """Best time of one execution of ``statement`` [s]."""
    return min(timeit.repeat(statement, number=number, repeat=repeat)) / number


def main() -> None:
    design = load_design()
    leg = design.leg
    rng = np.random.default_rng(0)
    n = 100_000
    feet = rng.uniform([-0.15, -0.1, 0.7], [0.15, 0.1, 0.88], size=(n, 3))
    lengths = inverse_kinematics(leg, feet)
    t_ik = best(lambda: inverse_kinematics(leg, feet, design.cylinders), 3)
    t_fk = best(lambda: forward_kinematics(leg, lengths, design.cylinders), 3)
    t_jac = best(lambda: ik_jacobian(leg, feet[:10_000]), 3)
    print(f"numpy IK batch of {n}: {t_ik * 1e3:.1f} ms = {t_ik / n * 1e9:.0f} ns per point")
    print(f"numpy FK batch of {n}: {t_fk * 1e3:.1f} ms = {t_fk / n * 1e9:.0f} ns per point")
    print(f"IK Jacobian (CasADi map) batch of 10000: {t_jac / 1e4 * 1e9:.0f} ns per point")
    one = feet[0]
    t_ik1 = best(lambda: inverse_kinematics(leg, one), 2000)
    print(f"numpy IK single point: {t_ik1 * 1e6:.1f} us per call")
    ik, fk = cf.ik_function(leg), cf.fk_function(leg)
    t_cik = best(lambda: ik(one), 5000)
    t_cfk = best(lambda: fk(lengths[0]), 5000)
    print(f"CasADi leg_ik per call: {t_cik * 1e6:.2f} us; leg_fk per call: {t_cfk * 1e6:.2f} us")
    mapped = ik.map(n)
    t_map = best(lambda: mapped(feet.T), 3)
    print(f"CasADi leg_ik mapped over {n}: {t_map / n * 1e9:.0f} ns per point")


if __name__ == "__main__":
    main()
