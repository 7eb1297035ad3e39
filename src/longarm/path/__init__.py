"""longarm's path layer."""
