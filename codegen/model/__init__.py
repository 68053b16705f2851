"""Symbolic model: CasADi expressions of the physics. Knows nothing of files or targets.

``rnea`` (forward and backward pass), ``fluid`` (buoyancy, added mass, drag), ``dynamics`` (M, h,
forward dynamics, kinematics), ``drives`` (eq. 1, observer, SACD, PID: what goes to firmware),
``plant`` (the true arm with its drives, for simulation)."""
