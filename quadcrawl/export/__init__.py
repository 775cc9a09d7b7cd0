"""quadcrawl.export."""
