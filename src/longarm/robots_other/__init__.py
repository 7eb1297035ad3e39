"""Standard robots (UR5, Panda) through example-robot-data, planned with the same paths and
the numerical IK (:mod:`~longarm.robots_other.standard`)."""
