"""longarm's viz layer."""
