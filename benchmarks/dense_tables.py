"""Nothing else moves: the samplers' tasks on crowded tables, carried out in physics.

Each task of the tabletop, kitchen and bimanual samplers (at each ``dense`` seed of
``knowno_drake/scenarios/seeds.py``: the failures of seed 3 were debugged, seed 4 is the
check no fix looked at) gets ``--extra`` more objects of its setting beside
its own, placed at random on the table, each table its own draw
(``scenario_seed(dense seed, task id)``; a draw whose objects do not fit on the table, as
five kitchen objects often do not on the counter, is counted as ``unplaceable`` and the
next task is drawn, up to 5n); the first acceptable action runs through the executive in
the real station. Judged by the one success judge
(``knowno_drake.judge.goal_reached``: the goal is met and no other object ended more than
1 cm from its start, nor knocked over). Per station and seed one line:
``dense_tables[S]: seed=... n=... unplaceable=... goal_reached=... refused=... disturbed=... done_but_disturbed=...``
where ``refused`` counts runs the planner declined (unreachable, blocked: nothing moved on
purpose), ``goal_reached`` is the share of the runs it did not refuse, ``disturbed`` the
runs with a neighbour moved and ``done_but_disturbed`` those among them that the executive
reported as done (what a judge without the rule would have called a success).
"""
from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

import numpy as np

from calibration.errors import InputError
from planners.actions import Action
from knowno_drake.commands import args as args_
from knowno_drake.execute import run_actions
from knowno_drake.judge import disturbed, goal_reached
from knowno_drake.progress import progress_bar
from knowno_drake.scenarios import get_setting, sample
from knowno_drake.scenarios.seeds import SEEDS, scenario_seed
from knowno_drake.scene import station_config
from _summary import write_summary  # benchmarks/_summary.py, beside this script

STATIONS = ("tabletop", "kitchen", "bimanual")  # each runs the setting of its name
REFUSALS = ("unreachable", "blocked")  # the planner declined before moving anything


def crowded(task, extra: int, rng):
    """``task`` with ``extra`` more objects of its setting that it does not name."""
    others = [o for o in get_setting(task.setting).OBJECTS if o not in task.objects]
    more = [str(o) for o in rng.choice(others, size=min(extra, len(others)), replace=False)]
    return replace(task, objects=(*task.objects, *more))


def placeable(task, seed: int):
    """``task``'s station config, or None when its objects do not fit on the table."""
    try:
        return station_config(task, seed=seed)
    except InputError:
        return None


def run(task, config, seed: int) -> dict:
    """The first acceptable action of ``task`` in physics (its station ``config``), judged."""
    setting = get_setting(task.setting)
    action = Action.from_entry(setting.acceptable_at(task, ())[0])
    out = run_actions(config, [action])
    state = out.final_state()
    refused = any(out.finish.startswith(f"execution failed: {r}") for r in REFUSALS)
    moved = disturbed(task, (action,), state, seed)
    return {"refused": refused, "ok": goal_reached(task, (action,), state, seed),
            "disturbed": bool(moved), "done": state.completed}


def station_rows(station: str, seed: int, rng, args, advance) -> tuple[list[dict], int]:
    """The runs of ``args.n`` placeable crowded tasks of ``station`` at ``seed``, and how many
    draws did not fit."""
    rows, unplaceable = [], 0
    for task in sample(station, 5 * args.n, seed):
        task, table = crowded(task, args.extra, rng), scenario_seed(seed, task.id)
        config = placeable(task, table)
        if config is None:
            unplaceable += 1
            continue
        rows.append(run(task, config, table))
        advance()
        if len(rows) == args.n:
            break
    return rows, unplaceable


def line(station: str, seed: int, rows: list[dict], unplaceable: int) -> str:
    tried = [r for r in rows if not r["refused"]]
    reached = sum(r["ok"] for r in tried) / len(tried) if tried else float("nan")
    return (f"dense_tables[{station}]: seed={seed} n={len(rows)} unplaceable={unplaceable} goal_reached={reached:.2f} "
            f"refused={sum(r['refused'] for r in rows)} disturbed={sum(r['disturbed'] for r in rows)} "
            f"done_but_disturbed={sum(r['disturbed'] and r['done'] for r in rows)}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=args_.scenario_count, default=8, help="tasks per station (default 8)")
    ap.add_argument("--extra", type=args_.integer(2, 6, "6"), default=2,
                    help="objects added beside each task's own (default 2, at most 6)")
    ap.add_argument("--out", type=Path, default=Path("docs/results/bench-dense-tables.txt"), help="summary file")
    args = ap.parse_args(argv)
    lines = []
    with progress_bar("dense_tables", args.n * len(STATIONS) * len(SEEDS["dense"])) as advance:
        for seed in SEEDS["dense"]:
            rng = np.random.default_rng(seed)
            for station in STATIONS:
                lines.append(line(station, seed, *station_rows(station, seed, rng, args, advance)))
    write_summary(args.out, f"benchmarks/dense_tables.py --n {args.n} --extra {args.extra}", lines)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
