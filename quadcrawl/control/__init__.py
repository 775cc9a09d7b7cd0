"""quadcrawl.control."""
