"""longarm's geometry layer."""
