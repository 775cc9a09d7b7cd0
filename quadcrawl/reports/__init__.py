"""Reports: the page model, the figures, and the stages of ``quadcrawl report``."""
