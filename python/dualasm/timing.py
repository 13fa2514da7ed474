"""Timing of 12-D paths: time-optimal along a spline through the waypoints (TOPP-RA, C++),
checked against a validator, else exact segment by segment; within the URDF joint velocity
limits and a configurable acceleration limit. As one 12-D path, both arms start and stop
together. C++: ``time_parameterize`` in planning/time_parameterization.h.
"""

from __future__ import annotations

import logging

import numpy as np

from . import _core
from .motion import as_validator
from .plan import Trajectory

_log = logging.getLogger(__name__)


def _limits12(robot, value, what: str, unit: str) -> np.ndarray:
    v = np.broadcast_to(np.asarray(value, dtype=float), (12,)).copy()
    if not np.all(np.isfinite(v)) or np.any(v <= 0):
        raise _core.InputError(f"{what} must be > 0 {unit} (a number or (12,)), got {value!r}")
    return v


def time_parameterize(
    robot,
    path,
    *,
    acceleration_limit=2.0,
    velocity_scale: float = 1.0,
    dt: float = 0.01,
    validator=None,
    resolution: float = 0.02,
    max_deviation: float | None = None,
) -> Trajectory:
    """Time-optimal timing of a 12-D path (N, 12) rad within the limits, at rest at both ends.

    Velocity limits are the URDF's (rad/s) times ``velocity_scale``; ``acceleration_limit``
    (rad/s², a number or (12,)). TOPP-RA runs along a cubic spline through the waypoints; the
    spline must stay valid (``validator``, checked at ``resolution`` rad) and, if
    ``max_deviation`` (rad) is given, within that distance of the polyline — otherwise the path
    is timed exactly, segment by segment, stopping at each waypoint. The samples (every ``dt``
    s) never exceed a limit. Returns a :class:`dualasm.plan.Trajectory` with ``qd``, ``qdd``.
    (C++: ``time_parameterize`` in planning/time_parameterization.h.)
    """
    path = np.asarray(path, dtype=float)
    if path.ndim != 2 or path.shape[1] != 12 or len(path) < 1:
        raise _core.InputError(f"path has shape {path.shape}, expected (N, 12) rad, N ≥ 1")
    if not np.all(np.isfinite(path)):
        raise _core.InputError("path has non-finite values")
    if not (dt > 0 and velocity_scale > 0):
        raise _core.InputError("dt and velocity_scale must be > 0")
    vmax = velocity_scale * np.r_[robot.velocity_limits("right"), robot.velocity_limits("left")]
    amax = _limits12(robot, acceleration_limit, "acceleration_limit", "rad/s²")
    r = _core.time_parameterize(
        path,
        vmax,
        amax,
        dt=dt,
        validator=None if validator is None else as_validator(validator),
        resolution=resolution,
        max_deviation=np.inf if max_deviation is None else float(max_deviation),
    )
    if r.exact:
        _log.info("time_parameterize: %s", r.message)
    return Trajectory(r.t, r.q, qd=r.qd, qdd=r.qdd)
