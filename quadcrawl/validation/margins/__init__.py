"""Static stability margins along a plan and the crawl-sequence study."""
