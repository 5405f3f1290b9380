"""Whether the named arm reaches: the bimanual scenarios' acceptable actions, at their positions.

For every scenario of the given files, the motion planner's own reach check
(``MotionPlanner.reaches``: the IK of ``pick``, no motion planned) of each acceptable action,
once with the moved object alone at its position as drawn (the sampler's table position mapped
onto the station, ``scene.bimanual_xy``) and once at the station positions
``scene.station_config`` gives it, beside the other objects. One line:
``bimanual_reach: n=... drawn_unreached=... placed_unreached=... moved=...`` where ``moved``
counts scenarios whose moved object the placement put elsewhere than drawn.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from planners.actions import Action
from knowno_drake import scene
from knowno_drake.progress import progress_bar
from knowno_drake.scenarios import get_setting
from knowno_drake.scenarios.io import read_tasks
from _summary import write_summary  # benchmarks/_summary.py, beside this script

SCENARIOS = ("data/records/bimanual-scenarios.jsonl", "data/records/bimanual-test-scenarios.jsonl")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", nargs="*", default=list(SCENARIOS),
                    help="bimanual scenario files (default: the committed calibration and test scenarios)")
    ap.add_argument("--out", type=Path, default=Path("docs/results/bench-bimanual-reach.txt"), help="summary file")
    args = ap.parse_args(argv)
    tasks = [t for path in args.scenarios for t in read_tasks(path, setting="bimanual")]
    planner, drawn_unreached, placed_unreached, moved = scene.bimanual_planner(), 0, 0, 0
    with progress_bar("bimanual_reach", len(tasks)) as advance:
        for task in tasks:
            where = {o.name: list(o.position) for o in scene.station_config(task).objects}
            actions = [Action.from_entry(e) for e in get_setting("bimanual").acceptable_at(task, ())]
            drawn = {o: scene.bimanual_xy(*task.meta["positions"][o]) for a in actions for o in a.objects}
            drawn_unreached += not all(planner.reaches(a, scene.motion_state({o: drawn[o] for o in a.objects}))
                                       for a in actions)
            placed_unreached += not all(planner.reaches(a, scene.motion_state(where)) for a in actions)
            moved += any(where[o] != drawn[o] for o in drawn)
            advance()
    write_summary(args.out, "benchmarks/bimanual_reach.py " + " ".join(args.scenarios),
                  [f"bimanual_reach: n={len(tasks)} drawn_unreached={drawn_unreached} "
                   f"placed_unreached={placed_unreached} moved={moved}"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
