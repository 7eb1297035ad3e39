"""longarm's ik layer."""
