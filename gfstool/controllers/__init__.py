"""Batched controllers as pure step functions over state arrays (population first, then scenarios)."""

from gfstool.controllers.pid import (
    GainsFn,
    PidConfig,
    PidState,
    pid_init,
    pid_output,
    pid_signals,
    pid_step,
    pid_track,
    scheduled_pid_step,
)

__all__ = [
    "GainsFn", "PidConfig", "PidState", "pid_init", "pid_output", "pid_signals", "pid_step", "pid_track",
    "scheduled_pid_step",
]
