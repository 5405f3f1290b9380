"""Both arms at once in physics: two picks at once against one after another, and hand-overs.

``bins``: each scene of the bimanual station has a block on each arm's side and one or two
tall objects (a bottle, cans) standing between them. The action is
``Action((left block, right block), "bins")``: "put the blocks in the bins", each arm's own
bin. Contenders: ``together`` (the planner's default: each arm takes one block, both move
at once) and ``one_by_one`` (the same planner with ``together=False``: one arm after the
other), on the same scenes. ``handover``: the banana at a random pose on one arm's half, a
block on the other's, and the action "put the banana in the other arm's bin", which no arm
alone can do: the planner hands it from arm to arm (one contender: nothing else does it;
``handed_over`` is the share of plans that used both arms).

Every run goes through the executive in the real station (physics, suction) and is judged
alike: success when the execution is done, the moved objects lie in a bin
(``knowno_drake.judge.state_satisfies``) and nothing else moved (the judge's one rule,
``knowno_drake.judge.displaced``: no other object more than 1 cm from its start, none
knocked over).
Medians over the solved scenes: ``plan_s`` (the executive's planning call), ``duration_s``
(the plan's motion) and ``sim_s`` (simulated time until done, in 0.25 s chunks, 0.5 s of
settling included); ``duration_ratio`` is the median of together / one_by_one over the
scenes both solved. Prints one line per family, ``two_arms[bins]: n=... together_success=...``,
and writes them to --out.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from planners.actions import Action
from planners.motion.planner import planner_for
from station.layout import planning_scene
from station.scenario import parse_station_config
from knowno_drake.judge import displaced, state_satisfies
from knowno_drake.execute import run_actions
from knowno_drake.commands import args as args_
from knowno_drake.progress import progress_bar
from _summary import write_summary  # benchmarks/_summary.py, beside this script

BLOCKS = ("red block", "green block", "yellow block")
TALL = ("bottled water", "Coke can", "Sprite can")
CONTENDERS = {"together": True, "one_by_one": False}


def _xy(rng, side: float, across=(0.2, 0.35)) -> tuple[float, float]:
    """A spot on the half of the table of ``side`` (+1 left, -1 right) that arm reaches,
    ``across`` m from the middle."""
    return float(rng.uniform(0.42, 0.58)), side * float(rng.uniform(*across))


def draw_bins(n: int, rng) -> list[tuple[dict, Action]]:
    """``n`` scenes (object -> {position, yaw}) and their action: a block on each side, 1-2
    tall objects between them."""
    out = []
    for _ in range(n):
        left, right = (str(b) for b in rng.choice(BLOCKS, 2, replace=False))
        scene = {left: _xy(rng, 1), right: _xy(rng, -1)}
        tall = rng.choice(TALL, int(rng.integers(1, 3)), replace=False)
        for k, name in enumerate(tall):  # side by side across the middle strip
            scene[str(name)] = (rng.uniform(0.42, 0.6), (k - (len(tall) - 1) / 2) * 0.14 + rng.uniform(-0.02, 0.02))
        out.append(({k: {"position": [round(float(x), 3), round(float(y), 3)]} for k, (x, y) in scene.items()},
                    Action((left, right), "bins")))
    return out


def draw_handover(n: int, rng) -> list[tuple[dict, Action]]:
    """``n`` scenes: the banana at a random yaw on one half, a block on the other, and the
    action that sends the banana to the other half's bin."""
    out = []
    for _ in range(n):
        side = float(rng.choice([1.0, -1.0]))
        banana = _xy(rng, side, across=(0.28, 0.38))  # out of the other arm's reach
        scene = {"banana": {"position": [round(v, 3) for v in banana], "yaw": round(float(rng.uniform(-np.pi, np.pi)), 3)},
                 str(rng.choice(BLOCKS)): {"position": [round(v, 3) for v in _xy(rng, -side)]}}
        out.append((scene, Action(("banana",), "right bin" if side > 0 else "left bin")))
    return out


def run(scene: dict, action: Action, together: bool = True) -> dict:
    """One contender on one scene: judged success and its timings."""
    config = parse_station_config({"station": "bimanual", "cameras": [],
                             "objects": [{"name": n, **placed} for n, placed in scene.items()]})
    out = run_actions(config, [action], planner=planner_for("bimanual", planning_scene("bimanual"), together=together))
    state = out.final_state()
    ok = state.completed and state_satisfies(state, action.to_entry()) and not displaced(config, (action,), state)
    plan = out.plans[-1]
    return {"ok": ok, "plan_s": plan.solve_time_s, "duration_s": plan.duration_s,
            "sim_s": out.timings["sim_time_s"], "both_arms": " and " in (plan.robot or "")}


def figures(rows: list[dict], n: int, prefix: str = "") -> str:
    """Success over ``n`` scenes and the medians over the solved ones."""
    solved = [r for r in rows if r["ok"]]
    med = {k: float(np.median([r[k] for r in solved])) if solved else float("nan") for k in ("plan_s", "duration_s", "sim_s")}
    return (f"{prefix}success={len(solved) / n:.2f} {prefix}plan_s={med['plan_s']:.2f} "
            f"{prefix}duration_s={med['duration_s']:.2f} {prefix}sim_s={med['sim_s']:.2f}")


def bins_line(n: int, results: dict[str, list[dict]]) -> str:
    both = [a["duration_s"] / b["duration_s"] for a, b in zip(results["together"], results["one_by_one"])
            if a["ok"] and b["ok"]]
    return " ".join([f"two_arms[bins]: n={n}", *(figures(rows, n, f"{name}_") for name, rows in results.items()),
                     f"duration_ratio={float(np.median(both)) if both else float('nan'):.2f}"])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=args_.seed, default=0, help="seed of the scene draw")
    ap.add_argument("--n", type=args_.scenario_count, default=10, help="scenes per family")
    ap.add_argument("--out", type=Path, default=Path("docs/results/bench-two-arms.txt"), help="summary file")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    bins, handovers = draw_bins(args.n, rng), draw_handover(args.n, rng)
    results: dict[str, list[dict]] = {name: [] for name in CONTENDERS}
    handed = []
    with progress_bar("two_arms", args.n * (len(CONTENDERS) + 1)) as advance:
        for scene, action in bins:
            for name, together in CONTENDERS.items():
                results[name].append(run(scene, action, together))
                advance()
        for scene, action in handovers:
            handed.append(run(scene, action))
            advance()
    lines = [bins_line(args.n, results), f"two_arms[handover]: n={args.n} {figures(handed, args.n)} "
                                         f"handed_over={sum(r['both_arms'] for r in handed) / args.n:.2f}"]
    write_summary(args.out, f"benchmarks/two_arms.py --seed {args.seed} --n {args.n}", lines)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
