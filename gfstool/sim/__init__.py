"""Closed-loop simulation: numba integrators (kernel), their spec and entry point (closed_loop), and the plain
scipy reference (reference)."""
