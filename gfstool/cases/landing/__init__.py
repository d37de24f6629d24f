"""Precision landing of a multirotor on a (moving) pad: thesis chapter 4, simulated with numpy.

Modules: ``frames`` (rotations), ``vehicle`` (velocity-setpoint multirotor), ``platform`` (pad on a rover),
``camera`` (pinhole camera, disc rendering, moments, eqs 4.1-4.9, AprilTag, IMU), ``kalman`` (relative-state
filter), ``mission`` (state machine), ``controllers`` (PID baseline and four FLCs), ``spec`` (YAML), ``sim``
(batched Monte Carlo landings and the GA entry point). Every state array has leading axis N = P * S
(population-major) inside the simulation. See docs/landing.md.
"""
