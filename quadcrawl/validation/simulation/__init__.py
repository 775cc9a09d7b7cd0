"""The PyBullet validation: terrain, robot, hydraulic servo, controllers and the tick loop."""
