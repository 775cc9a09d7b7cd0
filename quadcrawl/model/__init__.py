"""The robot model: the URDF written from a design and the Pinocchio mass model built on it."""
