"""Simulation in the loop (issue 12): sensors and estimators run while the physics runs, and
controllers close the loop on what they report.

- :mod:`.feedback`: what a controller sees (:class:`~.feedback.Observation`) and the
  interface of the sources that provide it (open loop, the simulator's truth, the estimate).
"""
