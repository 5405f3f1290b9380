"""Where SQP's time goes, on the frozen one-arm problems (tests/data/motion/problems.json).

Per family (the first --n problems): the CPU time of ``optimize_motion`` and the shares
spent inside SNOPT and in the dense verification of candidates (the rest: building the
problems, IK for the alternative initialisations, searching a candidate for the points to
constrain), and how many times the alternative initialisations (``default_vias``: an IK
through a raised midpoint) were asked for, at what CPU each. Then the CPU of one SNOPT
major iteration on the first clutter problem, with the iteration cap reached on purpose
(tolerances 1e-12, 30 iterations from the straight guess), without collision constraints
and with them at several control-point and sample counts. CPU times (this process), so a loaded machine moves them little.

Prints ``motion_profile[family]: ...`` lines and ``motion_profile[iteration]: ...``, and
writes them to --out.
"""
from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from pydrake.solvers import SolverOptions

from calibration.atomic import atomic_write
from planners.motion.geometry import Box
from planners.motion.trajopt import _SOLVER, TrajOptOptions, _problem, default_vias, optimize_motion, straight_guess
from station.layout import planning_scene
from knowno_drake.commands import args as args_

PROBLEMS = Path(__file__).resolve().parent.parent / "tests" / "data" / "motion" / "problems.json"
ROBOT = "iiwa_left"
ITERATIONS = 30
VARIANTS = {"no_collision": {}, "cp10_samples20": {}, "cp6_samples20": {"num_control_points": 6},
            "cp8_samples20": {"num_control_points": 8}, "cp10_samples10": {"collision_samples": 10},
            "cp10_samples40": {"collision_samples": 40}}


def problem_scene(scene, p):
    s = scene.with_obstacles(tuple(Box(b["name"], tuple(b["size"]), tuple(b["center"]), b["yaw"]) for b in p["boxes"]))
    return s, s.full_q({ROBOT: p["q0"]}), s.full_q({ROBOT: p["q1"]})


def family_line(scene, family: str, problems) -> str:
    total = snopt = check = 0.0
    solves, ok, vias = [], 0, []  # the CPU of each alternative initialisation asked for

    def timed_vias(s, q0, q1):
        t0 = time.process_time()
        out = default_vias(s, ROBOT, q0, q1)
        vias.append(time.process_time() - t0)
        return out
    for p in problems:
        s, q0, q1 = problem_scene(scene, p)
        t0 = time.process_time()
        res = optimize_motion(s, ROBOT, q0, q1, q_goal_guess=q1, via=lambda: timed_vias(s, q0, q1))
        total += time.process_time() - t0
        snopt, check = snopt + res.stats["snopt_cpu_s"], check + res.stats["check_cpu_s"]
        solves.append(res.stats["solves"])
        ok += res.success
    return (f"motion_profile[{family}]: n={len(problems)} success={ok / len(problems):.3f} "
            f"cpu_s_per_problem={total / len(problems):.3f} snopt_share={snopt / total:.3f} "
            f"verify_share={check / total:.3f} other_share={1 - (snopt + check) / total:.3f} "
            f"solves_per_problem={np.mean(solves):.2f} vias_asked={len(vias)} "
            f"vias_cpu_s_each={np.mean(vias) if vias else 0.0:.3f}")


def iteration_line(scene, p) -> str:
    s, q0, q1 = problem_scene(scene, p)
    parts = []
    for name, knobs in VARIANTS.items():
        opts = replace(TrajOptOptions(), **knobs)
        _, prog = _problem(s, {ROBOT: q1}, q0, opts, collision=name != "no_collision",
                           guess=straight_guess([q0, q1], opts))
        options = SolverOptions()
        for key, value in (("Major optimality tolerance", 1e-12), ("Major feasibility tolerance", 1e-12),
                           ("Major iterations limit", ITERATIONS)):
            options.SetOption(_SOLVER.solver_id(), key, value)
        t0 = time.process_time()
        _SOLVER.Solve(prog, None, options)
        parts.append(f"{name}_ms={1000 * (time.process_time() - t0) / ITERATIONS:.2f}")
    return f"motion_profile[iteration]: problem={p['id']} cpu_per_major_iteration " + " ".join(parts)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=args_.scenario_count, default=10, help="frozen problems per family")
    ap.add_argument("--out", type=Path, default=Path("docs/results/bench-motion_profile.txt"), help="summary file")
    args = ap.parse_args(argv)
    problems = json.loads(PROBLEMS.read_text())["problems"]
    scene = planning_scene("bimanual")
    lines = [f"# benchmarks/motion_profile.py --n {args.n} (CPU time of this process)"]
    for family in ("clutter", "bins", "shelf"):
        lines.append(family_line(scene, family, [p for p in problems if p["family"] == family][:args.n]))
        print(lines[-1], flush=True)
    lines.append(iteration_line(scene, next(p for p in problems if p["family"] == "clutter")))
    print(lines[-1])
    with atomic_write(args.out) as f:
        f.write("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
