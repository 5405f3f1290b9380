"""Two picks at once against one after another, in physics: same scenes, same action, same judge.

Each scene of the bimanual station has a block on each arm's side and one or two tall
objects (a bottle, cans) standing between them. The action is
``Action((left block, right block), "bins")``: "put the blocks in the bins", each arm's own
bin. Contenders: ``together`` (the planner's default: each arm takes one block, both move
at once) and ``one_by_one`` (the same planner with ``together=False``: one arm after the
other). Both run in the real station (physics, suction) through the executive and are
judged alike: success when the execution is done, both blocks lie in a bin
(``knowno_drake.episode.state_satisfies``) and no other object moved more than 1 cm.

Medians over the scenes: ``plan_s`` (the executive's planning call), ``duration_s`` (the
plan's motion) and ``sim_s`` (simulated time until done, in 0.25 s chunks, 0.5 s of
settling included); ``duration_ratio`` is the median of together / one_by_one over the
scenes both solved. Prints one line, ``two_arms[bins]: n=... together_success=... ...``, and
writes it to --out.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from calibration.atomic import atomic_write
from planners.actions import Action
from planners.motion.planner import planner_for
from station.layout import planning_scene
from station.scenario import parse_scenario
from knowno_drake.episode import state_satisfies
from knowno_drake.execute import run_actions
from knowno_drake.progress import progress_bar

BLOCKS = ("red block", "green block", "yellow block")
TALL = ("bottled water", "Coke can", "Sprite can")
MOVED_TOL = 0.01  # m another object may move
CONTENDERS = {"together": True, "one_by_one": False}


def draw(n: int, seed: int) -> list[dict[str, tuple[float, float]]]:
    """``n`` scenes (object -> world xy): a block on each side, 1-2 tall objects between."""
    rng = np.random.default_rng(seed)
    scenes = []
    for _ in range(n):
        left, right = rng.choice(BLOCKS, 2, replace=False)
        scene = {str(left): (rng.uniform(0.42, 0.58), rng.uniform(0.2, 0.35)),
                 str(right): (rng.uniform(0.42, 0.58), -rng.uniform(0.2, 0.35))}
        tall = rng.choice(TALL, int(rng.integers(1, 3)), replace=False)
        for k, name in enumerate(tall):  # side by side across the middle strip
            scene[str(name)] = (rng.uniform(0.42, 0.6), (k - (len(tall) - 1) / 2) * 0.14 + rng.uniform(-0.02, 0.02))
        scenes.append({k: (round(float(x), 3), round(float(y), 3)) for k, (x, y) in scene.items()})
    return scenes


def run(scene: dict, together: bool) -> dict:
    """One contender on one scene: judged success and its timings."""
    blocks = tuple(n for n in scene if n in BLOCKS)
    config = parse_scenario({"station": "bimanual", "cameras": [],
                             "objects": [{"name": n, "position": list(xy)} for n, xy in scene.items()]})
    out = run_actions(config, [Action(blocks, "bins")],
                      planner=planner_for("bimanual", planning_scene("bimanual"), together=together))
    ok = (out.finish == "all steps done"
          and state_satisfies(out.final_state(), {"object": list(blocks), "target": "bins"})
          and all(out.moved(n) < MOVED_TOL for n in scene if n not in blocks))
    plan = out.plans[-1]
    return {"ok": ok, "plan_s": plan.solve_time_s, "duration_s": plan.duration_s,
            "sim_s": out.timings["sim_time_s"]}


def summary(n: int, results: dict[str, list[dict]]) -> str:
    parts = [f"two_arms[bins]: n={n}"]
    for name, rows in results.items():
        solved = [r for r in rows if r["ok"]]
        med = {k: float(np.median([r[k] for r in solved])) if solved else float("nan")
               for k in ("plan_s", "duration_s", "sim_s")}
        parts.append(f"{name}_success={len(solved) / n:.2f} {name}_plan_s={med['plan_s']:.2f} "
                     f"{name}_duration_s={med['duration_s']:.2f} {name}_sim_s={med['sim_s']:.2f}")
    both = [a["duration_s"] / b["duration_s"] for a, b in zip(results["together"], results["one_by_one"])
            if a["ok"] and b["ok"]]
    parts.append(f"duration_ratio={float(np.median(both)) if both else float('nan'):.2f}")
    return " ".join(parts)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0, help="seed of the scene draw")
    ap.add_argument("--n", type=int, default=10, help="scenes")
    ap.add_argument("--out", type=Path, default=Path("docs/results/bench-two-arms.txt"), help="summary file")
    args = ap.parse_args(argv)
    scenes = draw(args.n, args.seed)
    results: dict[str, list[dict]] = {name: [] for name in CONTENDERS}
    with progress_bar("two_arms[bins]", args.n * len(CONTENDERS)) as advance:
        for scene in scenes:
            for name, together in CONTENDERS.items():
                results[name].append(run(scene, together))
                advance()
    line = summary(args.n, results)
    print(line, flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(args.out) as f:
        f.write(f"# benchmarks/two_arms.py --seed {args.seed} --n {args.n}\n{line}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
