"""Error hierarchy. Library code raises these; only the CLI turns them into one line and an exit code."""

from __future__ import annotations


class GfsError(Exception):
    """Base of every error gfstool raises on bad input or failed runs."""

    exit_code = 1


class SpecError(GfsError, ValueError):
    """A spec (YAML, FIS string, CLI override) is invalid. The message names file:line and field path."""

    exit_code = 2


class ParseError(SpecError):
    """A text format could not be parsed. The message names the position and what was expected."""


class SimulationError(GfsError, RuntimeError):
    """A simulation could not be set up or run."""


class ExportError(GfsError, ValueError):
    """An exporter was asked to write a feature its format cannot express."""


class WriteError(GfsError, OSError):
    """A file could not be written (full disk, read-only directory, permissions); the old file is unchanged."""


class RunDirError(GfsError, OSError):
    """A run directory is missing, incomplete, or would be overwritten."""


class CheckpointWriteError(RunDirError, WriteError):
    """A checkpoint could not be written; the previous checkpoint is unchanged."""


class MissingExtraError(GfsError):
    """An optional dependency is not installed; the message names the extra that installs it."""
