"""Performance measurements: timings, peers (Pinocchio), op counts, scaling."""
