"""Validation of a plan: static margins along it (Pinocchio) and the PyBullet simulation."""
