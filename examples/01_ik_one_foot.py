"""The inverse kinematics of one foot: cylinder lengths for a foot tip, and back.

Run: python examples/01_ik_one_foot.py

The foot tip is given in the paper's leg frame: origin at the hip, x forward, z toward the
ground, y to the robot's right (see quadcrawl.kinematics.frames). A foot the leg cannot
reach raises WorkspaceError, which names the violated condition; no NaN comes out.
"""

import numpy as np

from quadcrawl.design import load_design
from quadcrawl.errors import WorkspaceError
from quadcrawl.kinematics.frames import body_to_leg
from quadcrawl.kinematics.leg import forward_kinematics, inverse_kinematics


def main() -> None:
    design = load_design()  # the reference robot
    foot = np.array([0.05, 0.0, 0.85])  # [m], leg frame: 5 cm ahead, 0.85 m below the hip
    lengths = inverse_kinematics(design.leg, foot, design.cylinders)
    back = forward_kinematics(design.leg, lengths)
    print(f"foot tip {foot} m -> cylinders (up, dn, sw) {np.round(lengths, 6)} m")
    print(f"and back through eqs 15-25: {np.round(back, 9)} m "
          f"(error {np.max(np.abs(back - foot)):.1e} m)")

    # A foot given in the REP-103 body frame (x forward, y left, z up) goes through frames.
    hip = design.hips.of("LF")
    in_body = np.array([hip[0] + 0.05, hip[1], hip[2] - 0.85])
    print(f"LF foot at {in_body} m (body frame) is {body_to_leg(in_body, hip)} m in its "
          "leg frame")

    try:
        inverse_kinematics(design.leg, [0.0, 0.0, 1.2], design.cylinders)  # beyond reach
    except WorkspaceError as error:
        print(f"a foot 1.2 m below the hip: {error}")


if __name__ == "__main__":
    main()
