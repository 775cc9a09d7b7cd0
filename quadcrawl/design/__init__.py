"""quadcrawl.design."""
