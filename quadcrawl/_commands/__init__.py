"""Implementations of the ``quadcrawl`` subcommands, one module each (private)."""
