"""Free-motion planning on problems that need real planning: SQP vs OMPL, like with like.

Families of the bimanual station's left iiwa7 (7 DoF, the right arm standing at home):
``clutter`` (5-10 objects on the table, tall ones between start and goal), ``bins`` (from
the table into the left bin, whose walls block the straight path), ``shelf`` (over a box
fixture, sometimes under a shelf board above it). Families of both iiwas moving at once
(14 DoF, planners.motion.dual): ``handover`` (arm-to-arm: the giver carries a held box
from the table, over tall objects, to a hand-over pose in the middle where the receiver's
tool meets it) and ``twopicks`` (each arm from its side of the table to a pre-grasp point
in the middle strip, among tall objects). Each problem is a start and a goal
configuration (collision-free IK) in one collision model; problems whose straight
joint-space segment (over all moving joints) is collision-free are rejected at draw time.

Contenders get the same start, goal and scene, and are timed on the same span (the
planning call, from configurations to a path): ``sqp`` (planners.motion.trajopt, or
planners.motion.dual over both arms: KinematicTrajectoryOptimization + SNOPT, its own
verification of candidates inside),
``ompl_rrtc`` (RRTConnect + path simplification, up to 5 s) and ``ompl_bitstar`` (BIT*,
a fixed 1 s budget, then simplification); OMPL's valid states keep SQP's 1 cm clearance
and its motions are checked every 0.1% of the joint space's extent. Every returned path goes through the same dense
verifier (planners.motion.verify; for two arms at <= 1 cm of either end effector's travel).
Times are wall-clock and this process's CPU time (``_cpu_s``: what a loaded machine
moves least; BIT*'s budget is wall-clock). Metrics over the verified paths: path_len (end-effector path, m; both arms' summed),
duration_s (time-optimal Toppra retiming of the path; a polyline stops at each vertex), jerk (RMS joint jerk of that timed motion sampled at 100 Hz, rad/s^3) and
clearance_min (smallest signed distance along any verified path, m).

Prints one line per family, ``motion[clutter]: n=... success=... median_s=... ...``, and
writes them to --out (keeping the lines there of families not run). ``--freeze PATH`` and
``--freeze-dual PATH`` write the drawn one-arm and two-arm problems with SQP's recorded
cost bounds (the regression sets in tests/data/motion).
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou
from pydrake.trajectories import PiecewisePolynomial

from calibration.atomic import atomic_write
from planners.motion.dual import goal_configuration, handover_targets, optimize_dual, verify_robots
from planners.motion.geometry import Box
from planners.motion.ik import EETarget
from planners.motion.planner import BimanualPlanner
from planners.motion.scene import HeldObject, PlanningScene
from planners.motion.timing import retime
from planners.motion.trajopt import TrajOptOptions, default_vias, optimize_motion
from planners.motion.verify import dense_samples
from station.layout import planning_scene
from knowno_drake.commands import args as args_
from knowno_drake.progress import progress_bar

ROBOT = "iiwa_left"
BOTH = ("iiwa_left", "iiwa_right")
DUAL_FAMILIES = ("handover", "twopicks")
FAMILIES = ("clutter", "bins", "shelf") + DUAL_FAMILIES
EE_Z = 0.12  # m: start and goal tool heights above the table
RRTC_TIMEOUT_S = 5.0
BITSTAR_BUDGET_S = 1.0
OMPL_MARGIN = TrajOptOptions().margin  # m: the clearance a valid OMPL state keeps, as SQP's
OMPL_RESOLUTION = 0.001  # of the joint space's extent between motion-validity checks


# -- drawing problems ---------------------------------------------------------------------
def _point(rng, x=(0.42, 0.6), y=(0.05, 0.6), z=EE_Z) -> np.ndarray:
    return np.array([rng.uniform(*x), rng.uniform(*y), z])


def _boxes_clutter(rng, a, b, count=(5, 11)):
    """2-3 tall objects around the start-goal midpoint, the rest of ``count`` (a range: 5-10)
    objects elsewhere."""
    boxes, mid = [], 0.5 * (a + b)
    n_tall = int(rng.integers(2, 4))
    for k in range(int(rng.integers(*count))):
        tall = k < n_tall
        for _ in range(50):
            c = mid[:2] + rng.normal(0, 0.04, 2) if tall else _point(rng, (0.3, 0.7), (-0.1, 0.7))[:2]
            if min(np.linalg.norm(c - a[:2]), np.linalg.norm(c - b[:2])) > 0.09 and \
                    all(np.linalg.norm(c - np.array(o.center[:2])) > 0.08 for o in boxes):
                break
        else:
            continue
        w, h = (0.07, rng.uniform(0.22, 0.3)) if tall else (rng.uniform(0.04, 0.08), rng.uniform(0.03, 0.12))
        boxes.append(Box(f"object {k}", (w, w, h), (float(c[0]), float(c[1]), h / 2), float(rng.uniform(0, np.pi))))
    return tuple(boxes)


def robots_of(family: str) -> tuple[str, ...]:
    return BOTH if family in DUAL_FAMILIES else (ROBOT,)


def _mirror(p: np.ndarray) -> np.ndarray:
    return p * [1, -1, 1]


def _renamed(boxes, prefix: str):
    return tuple(Box(f"{prefix}{b.name}", b.size, b.center, b.yaw) for b in boxes)


def _draw_dual(family: str, rng, scene: PlanningScene, planner: BimanualPlanner):
    """One (extra boxes, held object or None, q0, q1) of a two-arm family, or None."""
    # Each arm starts on its own side; the right arm's points are the left arm's mirrored.
    a = [_point(rng, y=(0.25, 0.6)), _mirror(_point(rng, y=(0.25, 0.6)))]
    if family == "handover":
        giver, receiver = BOTH if rng.random() < 0.5 else BOTH[::-1]
        size = (0.05, 0.05, float(rng.uniform(0.08, 0.12)))
        held = HeldObject(giver, size)  # grasped at mid-height: its centre at the tool frame
        point = np.array([rng.uniform(0.45, 0.6), rng.uniform(-0.08, 0.08), rng.uniform(0.25, 0.4)])
        extra = _boxes_clutter(rng, a[BOTH.index(giver)], point)
    else:
        held, b = None, [_point(rng, y=(0.0, 0.2)), _mirror(_point(rng, y=(0.0, 0.2)))]
        extra = _boxes_clutter(rng, a[0], b[0], (3, 6)) + _renamed(_boxes_clutter(rng, a[1], b[1], (3, 6)), "right ")
    s = scene.with_obstacles(extra).with_held(held)
    q0 = s.full_q({})
    for robot, p in zip(BOTH, a):
        q0 = planner.ik(robot, q0, p, s) if q0 is not None else None
    if q0 is None:
        return None
    targets = handover_targets(s, giver, receiver, point, held) if held else \
        {r: EETarget(tuple(p)) for r, p in zip(BOTH, b)}
    q1 = goal_configuration(s, q0, targets)
    if q1 is None or straight_free(s, BOTH, q0, q1):
        return None
    return extra, held, q0, q1


def draw_problem(family: str, rng, scene: PlanningScene, planner: BimanualPlanner):
    """One (extra boxes, held object or None, q0, q1) of ``family``, or None when this draw
    is not usable."""
    if family in DUAL_FAMILIES:
        return _draw_dual(family, rng, scene, planner)
    if family == "clutter":
        a, b = _point(rng, y=(0.05, 0.3)), _point(rng, y=(0.4, 0.62))
        extra = _boxes_clutter(rng, a, b)
    elif family == "bins":
        a, b = _point(rng), np.array([rng.uniform(0.26, 0.34), rng.uniform(0.84, 0.92), rng.uniform(0.09, 0.13)])
        extra = ()
    else:
        a, b = _point(rng, y=(0.0, 0.25)), _point(rng, y=(0.45, 0.65))
        mid, h = 0.5 * (a + b), rng.uniform(0.2, 0.28)
        extra = (Box("box fixture", (rng.uniform(0.1, 0.2), 0.14, h), (float(mid[0]), float(mid[1]), h / 2),
                     float(np.arctan2(b[1] - a[1], b[0] - a[0]))),)
        if rng.random() < 0.5:
            extra += (Box("shelf board", (0.3, 0.35, 0.02), (float(mid[0]), float(mid[1]), h + rng.uniform(0.2, 0.3))),)
    s = scene.with_obstacles(extra)
    q_home = s.full_q({})
    q0 = planner.ik(ROBOT, q_home, a, s)
    q1 = planner.ik(ROBOT, q_home, b, s) if q0 is not None else None
    if q1 is None or straight_free(s, (ROBOT,), q0, q1):
        return None
    return extra, None, q0, q1


def dense_configurations(scene: PlanningScene, robots, traj):
    """Full positions along ``traj`` at <= 1 cm of travel of each robot's end effector."""
    for robot in robots:
        _, q, _ = dense_samples(scene, robot, traj)
        yield from q.T


def straight_free(scene: PlanningScene, robots, q0, q1) -> bool:
    """Whether the straight joint-space segment from ``q0`` to ``q1`` is collision-free."""
    segment = PiecewisePolynomial.FirstOrderHold([0.0, 1.0], np.column_stack([q0, q1]))
    return not any(scene.in_collision(q) for q in dense_configurations(scene, robots, segment))


def draw(family: str, n: int, seed: int, scene, planner):
    """``n`` problems of ``family`` and how many draws were rejected as straight-line feasible
    or unreachable."""
    rng = np.random.default_rng([seed, FAMILIES.index(family)])
    out, rejected = [], 0
    while len(out) < n:
        p = draw_problem(family, rng, scene, planner)
        if p is None:
            rejected += 1
        else:
            out.append(p)
    return out, rejected


# -- contenders -----------------------------------------------------------------------------
def sqp(scene, robots, q0, q1):
    if len(robots) > 1:
        return optimize_dual(scene, q0, q1, robots).trajectory
    res = optimize_motion(scene, ROBOT, q0, q1, q_goal_guess=q1, via=lambda: default_vias(scene, ROBOT, q0, q1))
    return res.trajectory


def _ompl(scene, robots, q0, q1, make_planner, budget_s):
    """OMPL over the joints of ``robots`` (one real vector space), the others at ``q0``."""
    sl = np.concatenate([np.arange(scene.slice(r).start, scene.slice(r).stop) for r in robots])
    dof = len(sl)
    space = ob.RealVectorStateSpace(dof)
    bounds = ob.RealVectorBounds(dof)
    for i in range(dof):
        bounds.setLow(i, float(scene.lower[sl][i]))
        bounds.setHigh(i, float(scene.upper[sl][i]))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)

    def full(state):
        q = q0.copy()
        q[sl] = [state[i] for i in range(dof)]
        return q

    # The same clearance SQP plans with (its verified result may come closer, as may OMPL's).
    ss.setStateValidityChecker(lambda s: scene.min_distance(full(s), OMPL_MARGIN) >= OMPL_MARGIN)
    ss.getSpaceInformation().setStateValidityCheckingResolution(OMPL_RESOLUTION)
    start, goal = space.allocState(), space.allocState()
    for i in range(dof):
        start[i], goal[i] = float(q0[sl][i]), float(q1[sl][i])
    ss.setStartAndGoalStates(start, goal)
    ss.setPlanner(make_planner(ss.getSpaceInformation()))
    if not (bool(ss.solve(budget_s)) and ss.haveExactSolutionPath()):
        return None
    ss.simplifySolution()
    path = ss.getSolutionPath()
    return np.column_stack([full(path.getState(i)) for i in range(path.getStateCount())])


def _polyline(scene, Q):
    """The waypoints ``Q`` as a piecewise-linear trajectory at half the joint speed limits."""
    dt = np.abs(np.diff(Q, axis=1)) / (0.5 * scene.velocity_limit[:, None])
    return PiecewisePolynomial.FirstOrderHold(np.concatenate([[0.0], np.cumsum(np.maximum(dt.max(axis=0), 1e-3))]), Q)


CONTENDERS = {
    "sqp": sqp,
    "ompl_rrtc": lambda scene, robots, q0, q1: _ompl(scene, robots, q0, q1, og.RRTConnect, RRTC_TIMEOUT_S),
    "ompl_bitstar": lambda scene, robots, q0, q1: _ompl(scene, robots, q0, q1, og.BITstar, BITSTAR_BUDGET_S),
}


# -- the common measurement -----------------------------------------------------------------
def timed_motion(scene, path):
    """Toppra's time-optimal motion along ``path`` (a trajectory, or waypoints: a polyline
    that stops at each vertex)."""
    if not isinstance(path, np.ndarray):
        return retime(scene, path)
    pieces = [retime(scene, PiecewisePolynomial.FirstOrderHold([0.0, 1.0], path[:, i:i + 2]))
              for i in range(path.shape[1] - 1)]
    if any(p is None for p in pieces):
        return None
    out = pieces[0]
    for p in pieces[1:]:
        p.shiftRight(out.end_time())
        out.ConcatenateInTime(p)
    return out


def jerk_rms(traj, hz: float = 100.0) -> float:
    t = np.arange(traj.start_time(), traj.end_time(), 1.0 / hz)
    q = np.column_stack([traj.value(ti).ravel() for ti in t])
    if q.shape[1] < 4:
        return 0.0
    j = np.diff(q, n=3, axis=1) * hz ** 3
    return float(np.sqrt(np.mean(np.sum(j ** 2, axis=0))))


def measure(scene, robots, path) -> dict | None:
    """The common verifier and metrics of one returned path (None: it fails verification)."""
    shape = _polyline(scene, path) if isinstance(path, np.ndarray) else path
    check = verify_robots(scene, robots, shape)
    if not check.ok:
        return None
    timed = timed_motion(scene, path)
    clearance = min(scene.min_distance(q) for q in dense_configurations(scene, robots, shape))
    return {"path_len": check.ee_path_length, "duration_s": timed.end_time() if timed else float("nan"),
            "jerk": jerk_rms(timed) if timed else float("nan"), "clearance_min": clearance}


def run_problem(scene, robots, q0, q1) -> dict[str, dict]:
    out = {}
    for name, plan in CONTENDERS.items():
        t0, c0 = time.perf_counter(), time.process_time()
        path = plan(scene, robots, q0, q1)
        dt, cpu = time.perf_counter() - t0, time.process_time() - c0
        m = measure(scene, robots, path) if path is not None else None
        out[name] = {"ok": m is not None, "s": dt, "cpu_s": cpu, **(m or {})}
    return out


def summary(family: str, n: int, rejected: int, results: list[dict]) -> str:
    parts = [f"motion[{family}]: n={n} rejected_straight_or_unreachable={rejected}"]
    for name in CONTENDERS:
        rs = [r[name] for r in results]
        ok = [r for r in rs if r["ok"]]
        times, cpu = [r["s"] for r in rs], [r["cpu_s"] for r in rs]
        pre = "" if name == "sqp" else name + "_"

        def mean(k):
            return np.mean([r[k] for r in ok]) if ok else float("nan")
        parts.append(f"{pre}success={len(ok) / len(rs):.3f} {pre}median_s={np.median(times):.3f} "
                     f"{pre}p95_s={np.percentile(times, 95):.3f} {pre}median_cpu_s={np.median(cpu):.3f} "
                     f"{pre}p95_cpu_s={np.percentile(cpu, 95):.3f} {pre}path_len={mean('path_len'):.3f} "
                     f"{pre}jerk={mean('jerk'):.1f} {pre}clearance_min="
                     f"{min((r['clearance_min'] for r in ok), default=float('nan')):.4f} "
                     f"{pre}duration_s={mean('duration_s'):.3f}")
    return " ".join(parts)


def freeze_record(family, k, extra, held, q0, q1, sqp_result) -> dict:
    """A frozen problem (the moving robots' joints) with SQP's cost bounds (1.25x its path
    length and duration + slack); a two-arm problem also records its held object."""
    n = 7 * len(robots_of(family))
    out = {"id": f"{family}-{k:02d}", "family": family, "q0": q0[:n].tolist(), "q1": q1[:n].tolist(),
           "boxes": [{"name": b.name, "size": list(b.size), "center": list(b.center), "yaw": b.yaw} for b in extra]}
    if held is not None:
        out["held"] = {"robot": held.robot, "size": list(held.size), "offset": held.offset}
    out["bounds"] = {"path_len": round(1.25 * sqp_result["path_len"] + 0.02, 3),
                     "duration_s": round(1.25 * sqp_result["duration_s"] + 0.1, 3)}
    return out


def merged(out: Path, lines: list[str]) -> list[str]:
    """``lines`` and the summary lines of the other families already in ``out``, in family order."""
    mine = {line.split("]")[0] for line in lines}
    kept = [line for line in (out.read_text().splitlines() if out.exists() else [])
            if line.startswith("motion[") and line.split("]")[0] not in mine]
    return sorted(lines + kept, key=lambda line: FAMILIES.index(line[len("motion["):].split("]")[0]))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=args_.seed, default=0, help="seed of the problem draw")
    ap.add_argument("--n", type=args_.scenario_count, default=10, help="problems per family")
    ap.add_argument("--families", nargs="+", choices=FAMILIES, default=list(FAMILIES), help="families to run")
    ap.add_argument("--out", type=Path, default=Path("docs/results/bench-motion.txt"), help="summary file")
    ap.add_argument("--freeze", type=Path, help="also write the one-arm problems with SQP's bounds (JSON)")
    ap.add_argument("--freeze-dual", type=Path, help="also write the two-arm problems with SQP's bounds (JSON)")
    args = ap.parse_args(argv)
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    scene = planning_scene("bimanual")
    planner = BimanualPlanner(scene)
    lines, frozen = [], []
    print("problems whose straight joint-space segment is collision-free are rejected at draw time")
    for family in args.families:
        problems, rejected = draw(family, args.n, args.seed, scene, planner)
        results = []
        with progress_bar(f"motion[{family}]", len(problems)) as advance:
            for k, (extra, held, q0, q1) in enumerate(problems):
                results.append(run_problem(scene.with_obstacles(extra).with_held(held), robots_of(family), q0, q1))
                if results[-1]["sqp"]["ok"]:
                    frozen.append(freeze_record(family, k, extra, held, q0, q1, results[-1]["sqp"]))
                advance()
        lines.append(summary(family, args.n, rejected, results))
        print(lines[-1], flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    lines = merged(args.out, lines)
    kept = [f for f in FAMILIES if f not in args.families and any(x.startswith(f"motion[{f}]") for x in lines)]
    runs = f"--seed {args.seed} --n {args.n}" + (f" --families {' '.join(args.families)} (the lines of "
                                                  f"{' '.join(kept)} kept from an earlier run)" if kept else "")
    with atomic_write(args.out) as f:
        f.write(f"# benchmarks/motion.py {runs}; straight-line-feasible problems "
                "rejected at draw time\n" + "\n".join(lines) + "\n")
    for path, dual, what in ((args.freeze, False, "left iiwa joints, extra obstacle boxes"),
                             (args.freeze_dual, True, "both iiwas' joints, extra obstacle boxes, held object")):
        if path:
            with atomic_write(path) as f:
                json.dump({"about": f"benchmarks/motion.py --seed {args.seed} --n {args.n} --freeze: problems "
                                    f"({what}) with SQP's recorded bounds",
                           "problems": [p for p in frozen if (p["family"] in DUAL_FAMILIES) == dual]}, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
