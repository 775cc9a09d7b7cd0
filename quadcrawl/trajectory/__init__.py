"""quadcrawl.trajectory."""
