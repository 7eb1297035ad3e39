"""longarm's trajectory layer."""
