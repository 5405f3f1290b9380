"""Joint-space motions as SQP trajectory optimization (Drake KinematicTrajectoryOptimization,
B-spline, solved by SNOPT) with a relaxed warm start and several initialisations."""
from __future__ import annotations

import itertools
import time
from dataclasses import dataclass, field, replace

import numpy as np
from pydrake.multibody.inverse_kinematics import MinimumDistanceLowerBoundConstraint
from pydrake.planning import KinematicTrajectoryOptimization
from pydrake.solvers import SnoptSolver, SolverOptions
from pydrake.trajectories import BsplineTrajectory, PiecewisePolynomial

from planners.motion.ik import EETarget, add_ee_constraints, robot_bounds, solve_ik
from planners.motion.scene import PlanningScene
from planners.motion.verify import Verification, verify

_SOLVER = SnoptSolver()
FEASIBILITY_TOL = 1e-4  # on every constraint of an iterate stopped by the iteration cap (SNOPT's own)
RELAXED_ITERATIONS = 300  # SNOPT's cap on the relaxed solve (no collision constraints: cheap iterations)


@dataclass(frozen=True)
class TrajOptOptions:
    """Knobs of one optimization: control points, collision samples, the constraints' margin
    (m), the clearance (m) a verified motion keeps everywhere and SNOPT's major-iteration
    cap per solve."""

    num_control_points: int = 10
    collision_samples: int = 20
    margin: float = 0.01
    influence: float = 0.03
    clearance: float = 0.005
    duration: tuple[float, float] = (0.2, 10.0)
    duration_weight: float = 1.0
    path_length_weight: float = 1.0
    major_iterations: int = 40
    refine_rounds: int = 2


@dataclass
class MotionResult:
    """Outcome of :func:`optimize_motion`: trajectory over the full position vector or None."""

    success: bool
    reason: str
    trajectory: object | None
    verification: Verification | None = None
    stats: dict = field(default_factory=dict)


def _problem(scene, goals: dict, q0, opts, *, collision: bool, guess, extra_samples=()):
    """The optimization moving the robots of ``goals`` (each to an :class:`EETarget` or to its
    block of a full position vector); the other robots stay at ``q0``. The collision
    constraints sit at ``opts.collision_samples`` evenly spaced and at ``extra_samples``
    (normalized times)."""
    n = scene.plant.num_positions()
    kto = KinematicTrajectoryOptimization(n, opts.num_control_points, spline_order=4)
    prog = kto.get_mutable_prog()
    kto.AddDurationCost(opts.duration_weight)
    kto.AddPathLengthCost(opts.path_length_weight)
    lo, hi = robot_bounds(scene, tuple(goals), q0)
    kto.AddPositionBounds(lo, hi)
    vmax = scene.velocity_limit.copy()
    kto.AddVelocityBounds(-vmax, vmax)
    amax = scene.acceleration_limit
    kto.AddAccelerationBounds(-amax, amax)
    kto.AddDurationConstraint(*opts.duration)
    kto.AddPathPositionConstraint(q0, q0, 0.0)
    zeros = np.zeros(n)
    kto.AddPathVelocityConstraint(zeros, zeros, 0.0)
    kto.AddPathVelocityConstraint(zeros, zeros, 1.0)
    ctx = scene.plant_context
    # One end-point constraint: joint goals fixed, EE-goal robots free, the others at q0.
    end_lo, end_hi = np.array(q0, dtype=float), np.array(q0, dtype=float)
    for robot, goal in goals.items():
        sl = scene.slice(robot)
        if isinstance(goal, EETarget):
            add_ee_constraints(scene, robot, goal, ctx, lambda c: kto.AddPathPositionConstraint(c, 1.0))
            end_lo[sl], end_hi[sl] = -np.inf, np.inf
        else:
            end_lo[sl] = end_hi[sl] = np.asarray(goal)[sl]
    if np.isfinite(end_lo).any():
        kto.AddPathPositionConstraint(end_lo, end_hi, 1.0)
    if collision:
        con = MinimumDistanceLowerBoundConstraint(scene.plant, opts.margin, ctx, None, opts.influence)
        for s in np.union1d(np.linspace(0, 1, opts.collision_samples)[1:-1], extra_samples):
            kto.AddPathPositionConstraint(con, s)
    kto.SetInitialGuess(guess)
    return kto, prog


def straight_guess(q_points: list[np.ndarray], opts: TrajOptOptions) -> BsplineTrajectory:
    """A B-spline in normalized time through ``q_points`` (piecewise linear) as a guess."""
    pp = PiecewisePolynomial.FirstOrderHold(np.linspace(0.0, 1.0, len(q_points)), np.column_stack(q_points))
    ctrl = np.column_stack([pp.value(s).ravel() for s in np.linspace(0.0, 1.0, opts.num_control_points)])
    basis = KinematicTrajectoryOptimization(ctrl.shape[0], opts.num_control_points, spline_order=4).basis()
    return BsplineTrajectory(basis, [ctrl[:, [i]] for i in range(ctrl.shape[1])])


def _solve(prog, opts):
    """SNOPT's result and whether its point is feasible. The costs only shape a motion that
    is verified afterwards, so a loose optimality tolerance and a low iteration cap keep
    SNOPT from polishing: an iterate stopped by the cap counts when it satisfies every
    constraint (SNOPT is usually feasible long before it is optimal)."""
    options = SolverOptions()
    for key, value in (("Major optimality tolerance", 1e-2), ("Major feasibility tolerance", FEASIBILITY_TOL),
                       ("Major iterations limit", opts.major_iterations)):
        options.SetOption(_SOLVER.solver_id(), key, value)
    result = _SOLVER.Solve(prog, None, options)
    feasible = result.is_success() or prog.CheckSatisfied(prog.GetAllConstraints(), result.GetSolution(),
                                                          FEASIBILITY_TOL)
    return result, feasible


def optimize_motion(scene: PlanningScene, robot: str, q0: np.ndarray, goal, *, q_goal_guess: np.ndarray,
                    via=(), opts: TrajOptOptions = TrajOptOptions()) -> MotionResult:
    """Optimize a motion of ``robot`` from ``q0`` to ``goal`` (an :class:`EETarget` or a full
    position vector); other robots stay at their ``q0`` values. See :func:`optimize_goals`."""
    return optimize_goals(scene, q0, {robot: goal}, q_goal_guess=q_goal_guess, via=via, opts=opts,
                          check=lambda traj: verify(scene, robot, traj, clearance=opts.clearance))


def optimize_goals(scene: PlanningScene, q0: np.ndarray, goals: dict, *, q_goal_guess: np.ndarray, check,
                   via=(), opts: TrajOptOptions = TrajOptOptions(), via_first: bool = False) -> MotionResult:
    """Optimize one motion of all the robots of ``goals`` at once (robot -> :class:`EETarget`
    or full position vector whose block is its goal) from ``q0``; ``check(traj)`` is the
    dense verification of a candidate (a :class:`Verification`).

    First the relaxed problem (no collision constraints) from the straight-line guess; if
    its solution passes dense verification it is the answer, else it warm-starts the full
    problem with minimum-distance constraints. Then the ``via`` initialisations (lists of
    intermediate configurations, or a callable returning them, called only when needed)
    are tried in turn. Each solve stops at ``opts.major_iterations``; one still infeasible
    there is continued for four times as many: the relaxed warm start at once, the vias
    after all of them have had their first solve. With ``via_first`` the first via is
    tried before the relaxed warm start. The first verified solution wins.
    """
    stats = {"solves": 0, "snopt_info": [], "relaxed_ok": False, "snopt_cpu_s": 0.0, "check_cpu_s": 0.0}
    last = "not_converged"

    def check_timed(traj):
        t0 = time.process_time()
        verdict = check(traj)
        stats["check_cpu_s"] += time.process_time() - t0
        return verdict

    def solve(o, collision, guess, extra=()):
        kto, prog = _problem(scene, goals, q0, o, collision=collision, guess=guess, extra_samples=extra)
        t0 = time.process_time()
        result, feasible = _solve(prog, o)
        stats["snopt_cpu_s"] += time.process_time() - t0
        stats["solves"] += 1
        stats["snopt_info"].append(int(result.get_solver_details().info))
        return kto, result, feasible

    def constrained(o, guess):
        """The verified motion from ``guess``, or None and the iterate to continue (None: give up).
        A solution that comes closer than the margin between the collision samples is
        solved again, warm-started from itself, with samples added where it came close (at
        most ``o.refine_rounds`` times, while there are new such points), then once with
        twice the samples and margin."""
        nonlocal last
        extra, rounds = np.zeros(0), 0
        while True:
            stage = o if rounds <= o.refine_rounds else \
                replace(o, collision_samples=2 * o.collision_samples, margin=2 * o.margin)
            kto, result, feasible = solve(stage, True, guess, extra)
            guess = result_guess(kto, result)
            if not feasible:
                return None, guess if rounds == 0 else None
            traj = kto.ReconstructTrajectory(result)
            verdict = check_timed(traj)
            if verdict.ok:
                return MotionResult(True, "ok", traj, verdict, stats), None
            last = "verification_failed"
            stats["verification"] = verdict.reason
            if stage is not o:
                return None, None
            more = np.setdiff1d(close_points(scene, guess, o.margin), extra) if rounds < o.refine_rounds else ()
            extra = np.union1d(extra, more)
            rounds = rounds + 1 if len(more) else o.refine_rounds + 1

    guess = straight_guess([q0, q_goal_guess], opts)
    kto, result, feasible = solve(replace(opts, major_iterations=RELAXED_ITERATIONS), False, guess)
    if feasible:
        traj = kto.ReconstructTrajectory(result)
        verdict = check_timed(traj)
        if verdict.ok:
            stats["relaxed_ok"] = True
            return MotionResult(True, "ok", traj, verdict, stats)
        guess = result_guess(kto, result)

    def vias():
        for v in via() if callable(via) else via:  # asked for only once the first guess has failed
            yield straight_guess([q0, *v, q_goal_guess], opts)

    def initial():
        rest = vias()
        if via_first:
            yield from itertools.islice(rest, 1)
        yield guess
        yield from rest

    longer = replace(opts, major_iterations=4 * opts.major_iterations)
    stuck = []
    for g in initial():
        res, rest = constrained(opts, g)
        if res is None and rest is not None:
            if g is guess:  # the warm start from the relaxed solution is the likeliest: continued at once
                res, _ = constrained(longer, rest)
            else:
                stuck.append(rest)
        if res is not None:
            return res
    for g in stuck:
        res, _ = constrained(longer, g)
        if res is not None:
            return res
    return MotionResult(False, last, None, None, stats)


CLOSE_GRID = 200  # normalized-time samples searched for the points closer than the margin


def close_points(scene: PlanningScene, path, margin: float) -> np.ndarray:
    """Normalized times of ``path`` (over the full position vector, in [0, 1]) where it
    comes closer than ``margin`` to anything: the deepest of each run of close samples."""
    s = np.linspace(0.0, 1.0, CLOSE_GRID)[1:-1]
    d = np.array([scene.min_distance(path.value(si).ravel(), margin) for si in s])
    idx = np.flatnonzero(d < margin)
    runs = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1) if len(idx) else []
    return np.array([s[r[np.argmin(d[r])]] for r in runs])


def result_guess(kto, result) -> BsplineTrajectory:
    """The solved path in normalized time (a warm start for the next problem)."""
    ctrl = result.GetSolution(kto.control_points())
    return BsplineTrajectory(kto.basis(), [ctrl[:, [i]] for i in range(ctrl.shape[1])])


def default_vias(scene: PlanningScene, robot: str, q0: np.ndarray, q_goal: np.ndarray) -> list[list[np.ndarray]]:
    """Alternative initialisations: through the home posture, and through a raised midpoint."""
    sl = scene.slice(robot)
    home = q0.copy()
    home[sl] = scene.robot(robot).home
    mid = 0.5 * (scene.ee_pose(robot, q0).translation() + scene.ee_pose(robot, q_goal).translation())
    q_mid = solve_ik(scene, robot, EETarget(tuple(mid + [0, 0, 0.2]), pos_tol=0.05), [home], min_distance=0.02)
    return [[home]] + ([[q_mid]] if q_mid is not None else [])
