"""Figures from result objects (matplotlib imported lazily; callers select the backend, Agg in tests)."""
