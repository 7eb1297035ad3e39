"""longarm's robot layer."""
