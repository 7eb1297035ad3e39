"""longarm's dynamics layer."""
