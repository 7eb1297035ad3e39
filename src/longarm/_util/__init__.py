"""longarm's _util layer."""
