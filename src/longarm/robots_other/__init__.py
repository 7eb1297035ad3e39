"""longarm's robots_other layer."""
