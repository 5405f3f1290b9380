"""Time-optimal retiming of joint paths with Drake's Toppra, under the joints' velocity and
acceleration limits and optionally an end-effector speed limit (used near the table)."""
from __future__ import annotations

import logging

import numpy as np
from pydrake.multibody.optimization import CalcGridPointsOptions, Toppra
from pydrake.trajectories import PathParameterizedTrajectory, PiecewisePolynomial

from planners.motion.scene import PlanningScene

KNOT_DT = 0.02  # s between the knots of the resampled trajectory
LIMIT_FRACTION = 0.97  # of each limit: room for the resampling between knots
NEAR_TABLE_EE_SPEED = 0.25  # m/s: the Cartesian speed limit of straight moves near the table
GRID_POINTS = (100, 211, 401)  # minimum Toppra grid sizes tried in turn


def retime(scene: PlanningScene, path, *, robot: str | None = None, ee_speed: float | None = None):
    """The time-optimal, rest-to-rest trajectory along ``path`` (full positions, any time
    parameterization) as a cubic-Hermite PiecewisePolynomial from t=0; with ``ee_speed``,
    ``robot``'s end effector moves no faster than that (m/s). Where Toppra fails on every
    grid, the path is slowed uniformly until every limit holds instead."""
    q0, q1 = path.value(path.start_time()).ravel(), path.value(path.end_time()).ravel()
    if path.end_time() <= path.start_time() or np.allclose(q0, q1, atol=1e-9) and _is_constant(path):
        return PiecewisePolynomial.ZeroOrderHold([0.0, KNOT_DT], np.column_stack([q0, q0]))
    s = next((s for s in _solutions(scene, path, robot, ee_speed) if s is not None), None)
    timed = PathParameterizedTrajectory(path, s if s is not None else _uniform(scene, path, robot, ee_speed))
    t = np.linspace(0.0, timed.end_time(), max(3, int(np.ceil(timed.end_time() / KNOT_DT)) + 1))
    Q = np.column_stack([timed.value(ti).ravel() for ti in t])
    V = np.column_stack([timed.EvalDerivative(ti, 1).ravel() for ti in t])
    V[:, 0] = V[:, -1] = 0.0
    return PiecewisePolynomial.CubicHermite(t, Q, V)


def _solutions(scene, path, robot, ee_speed):
    """Toppra's path parameterizations on finer and finer grids (its backward pass can fail
    numerically at one knot of a grid and not of another). Drake's error log of a failed
    grid is kept quiet: a failure on every grid falls back to :func:`_uniform`."""
    v, a = LIMIT_FRACTION * scene.velocity_limit, LIMIT_FRACTION * scene.acceleration_limit
    for min_points in GRID_POINTS:
        options = CalcGridPointsOptions()
        options.min_points = min_points
        toppra = Toppra(path, scene.plant, Toppra.CalcGridPoints(path, options))
        toppra.AddJointVelocityLimit(-v, v)
        toppra.AddJointAccelerationLimit(-a, a)
        if ee_speed is not None:
            toppra.AddFrameTranslationalSpeedLimit(scene.ee_frame(robot), ee_speed)
        with _quiet_drake():
            solution = toppra.SolvePathParameterization()
        yield solution


def _uniform(scene, path, robot, ee_speed, samples: int = 400):
    """A linear time scaling (t -> path time) slowing ``path`` just enough that its joint
    velocities and accelerations, and the end effector's speed, stay within the limits."""
    t0, t1 = path.start_time(), path.end_time()
    t = np.linspace(t0, t1, samples)
    v = np.column_stack([path.EvalDerivative(ti, 1).ravel() for ti in t])
    a = np.column_stack([path.EvalDerivative(ti, 2).ravel() for ti in t])
    vmax, amax = LIMIT_FRACTION * scene.velocity_limit, LIMIT_FRACTION * scene.acceleration_limit
    k = max(np.max(np.abs(v) / vmax[:, None]), np.sqrt(np.max(np.abs(a) / amax[:, None])), 1e-3)
    if ee_speed is not None:
        p = np.array([scene.ee_pose(robot, path.value(ti).ravel()).translation() for ti in t])
        k = max(k, np.max(np.linalg.norm(np.diff(p, axis=0), axis=1) / np.diff(t)) / ee_speed)
    return PiecewisePolynomial.FirstOrderHold([0.0, k * (t1 - t0)], np.array([[t0, t1]]))


class _quiet_drake:
    """Raise the ``drake`` Python logger (where pydrake sends Drake's log) above ERROR."""

    def __enter__(self):
        self._logger = logging.getLogger("drake")
        self._level = self._logger.level
        self._logger.setLevel(logging.CRITICAL)

    def __exit__(self, *exc):
        self._logger.setLevel(self._level)


def _is_constant(path) -> bool:
    qs = [path.value(s).ravel() for s in np.linspace(path.start_time(), path.end_time(), 5)]
    return all(np.allclose(q, qs[0], atol=1e-9) for q in qs)
