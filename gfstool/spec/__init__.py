"""User-facing specs: strict pydantic models and a YAML loader that keeps line numbers."""
