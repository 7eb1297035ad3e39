"""longarm's kinematics layer."""
