"""quadcrawl.validation."""
