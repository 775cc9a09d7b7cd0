"""quadcrawl.kinematics."""
