"""longarm's planning layer."""
