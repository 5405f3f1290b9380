"""Bimanual pick-and-place planning: the SQP planner vs OMPL RRTConnect (+ simplification).

N tasks drawn with a seed from the bimanual distribution (a random object at a random spot
on the table; the reachable arm puts it in its bin, hands it over or moves it to the front
of the table). The SQP planner plans the whole task; OMPL then plans the same free-space
motions (approach, transfer: same start and IK goal configurations, same collision model
with the held object) and its paths go through the same dense verification.
Prints ``trajopt: n=... success=... median_s=... p95_s=... path_len=... ompl_success=...
ompl_median_s=... ompl_path_len=...`` (path_len: mean end-effector path of those motions, m;
median_s: whole-task planning time).
"""
from __future__ import annotations

import argparse
import time

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou
from pydrake.trajectories import PiecewisePolynomial

from planners.actions import Action
from planners.motion.planner import MotionState, planner_for
from planners.motion.verify import verify
from station.layout import planning_scene, station

OBJECTS = {"apple": (0.08, 0.08, 0.08), "mango": (0.1, 0.07, 0.08), "coke can": (0.066, 0.066, 0.12),
           "red block": (0.045, 0.045, 0.045), "banana": (0.18, 0.05, 0.04)}
TARGETS = ("bin", "hand-over", "front of table")
FREE_PHASES = ("approach", "transfer")


def draw_tasks(planner, rng, n):
    """``n`` (action, state) pairs whose object some arm reaches (others are redrawn)."""
    area = station("bimanual").object_area
    q = planner.scene.full_q({})
    tasks = []
    while len(tasks) < n:
        name = rng.choice(list(OBJECTS))
        size = OBJECTS[name]
        c = (rng.uniform(*area.x), rng.uniform(*area.y), size[2] / 2)
        arms = [r for r in planner.scene.robots if planner.reachable(r.name, q, [(c[0], c[1], 0.04)])]
        if not arms:
            continue
        arm = arms[rng.integers(len(arms))].side
        kind = TARGETS[rng.integers(len(TARGETS))]
        target = f"{arm} bin" if kind == "bin" else kind
        tasks.append((Action((name,), target, arm), MotionState({}, {name: c}, {name: size})))
    return tasks


def ompl_motion(scene, robot, q0, q1, timeout=5.0):
    """RRTConnect + simplification from ``q0`` to ``q1`` (full vectors) for ``robot``'s joints."""
    sl = scene.slice(robot)
    dof = sl.stop - sl.start
    space = ob.RealVectorStateSpace(dof)
    bounds = ob.RealVectorBounds(dof)
    for i in range(dof):
        bounds.setLow(i, float(scene.lower[sl][i]))
        bounds.setHigh(i, float(scene.upper[sl][i]))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    base = q0.copy()

    def full(state):
        q = base.copy()
        q[sl] = [state[i] for i in range(dof)]
        return q

    ss.setStateValidityChecker(lambda s: not scene.in_collision(full(s)))
    ss.getSpaceInformation().setStateValidityCheckingResolution(0.002)
    start, goal = space.allocState(), space.allocState()
    for i in range(dof):
        start[i], goal[i] = float(q0[sl][i]), float(q1[sl][i])
    ss.setStartAndGoalStates(start, goal)
    ss.setPlanner(og.RRTConnect(ss.getSpaceInformation()))
    t0 = time.perf_counter()
    solved = bool(ss.solve(timeout)) and ss.haveExactSolutionPath()
    if not solved:
        return None, time.perf_counter() - t0
    ss.simplifySolution()
    path = ss.getSolutionPath()
    Q = np.column_stack([full(path.getState(i)) for i in range(path.getStateCount())])
    dt = np.abs(np.diff(Q[sl], axis=1)) / (0.5 * scene.velocity_limit[sl, None])
    times = np.concatenate([[0.0], np.cumsum(np.maximum(dt.max(axis=0), 1e-3))])
    return PiecewisePolynomial.FirstOrderHold(times, Q), time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0, help="seed of the task draw")
    ap.add_argument("--n", type=int, default=30, help="number of tasks")
    args = ap.parse_args(argv)
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    planner = planner_for("bimanual", planning_scene("bimanual"))
    rng = np.random.default_rng(args.seed)
    sqp_t, sqp_ok, sqp_len, om_t, om_ok, om_len = [], [], [], [], [], []
    for action, state in draw_tasks(planner, rng, args.n):
        q = planner.scene.full_q(state.q)
        res = planner.plan(action, state)
        sqp_t.append(res.solve_time_s)
        sqp_ok.append(res.success)
        if not res.success:
            continue
        motions, ok, t_sum, ln = 0.0, True, 0.0, 0.0
        for ph in res.trajectories:
            q_next = q.copy()
            q_next[planner.scene.slice(ph.robot)] = ph.trajectory.value(ph.trajectory.end_time()).ravel()
            if ph.name in FREE_PHASES:
                scene = planner.scene.with_held(ph.held)
                motions += ph.ee_path_length
                traj, dt = ompl_motion(scene, ph.robot, q, q_next)
                t_sum += dt
                check = verify(scene, ph.robot, traj) if traj is not None else None
                ok = ok and bool(check and check.ok)
                ln += check.ee_path_length if check else 0.0
            q = q_next
        sqp_len.append(motions)
        om_t.append(t_sum)
        om_ok.append(ok)
        if ok:
            om_len.append(ln)
    print(f"trajopt: n={args.n} success={np.mean(sqp_ok):.3f} median_s={np.median(sqp_t):.3f} "
          f"p95_s={np.percentile(sqp_t, 95):.3f} path_len={np.mean(sqp_len):.3f} "
          f"ompl_success={np.mean(om_ok):.3f} ompl_median_s={np.median(om_t):.3f} "
          f"ompl_path_len={np.mean(om_len) if om_len else float('nan'):.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
