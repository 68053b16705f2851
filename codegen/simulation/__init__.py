"""Simulation: time and scenarios. The Python closed loop and the C harness read the same files.

``trajectory`` (reference path, IK), ``closed_loop`` (Python reference), ``faults``, ``harness_io``
(shared files), ``harness`` (build and run the C harness; the shared loop setup), ``compare``."""
