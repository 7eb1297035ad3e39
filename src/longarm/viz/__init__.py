"""The paper's figures (:mod:`~longarm.viz.plots`) and the meshcat viewer on loopback
(:mod:`~longarm.viz.viewer`, :mod:`~longarm.viz.server`). Nothing is imported here, so that
the figures do not load meshcat."""
