"""``knowno demo``: KnowNo episodes in the tabletop and bimanual stations, with a report."""
from __future__ import annotations

import time
from contextlib import nullcontext
from pathlib import Path


def register(sub) -> None:
    p = sub.add_parser(
        "demo", help="run KnowNo episodes through the stations' physics and write a report",
        description="Run a few episodes with the embedded LLM: the planner scores its options, "
        "builds the conformal prediction set with the stored calibration, acts when the set is "
        "one option and asks otherwise (a simulated person answers, or you with --interactive); "
        "the executive plans and runs the motion in the simulated station. Writes DIR/report.md "
        "and one self-contained Meshcat HTML recording per episode.")
    p.add_argument("--out", default="out/demo", metavar="DIR",
                   help="directory for report.md and the recordings (default: out/demo)")
    p.add_argument("--meshcat", action="store_true",
                   help="also serve a live Meshcat view while the episodes run (its URL is printed)")
    p.add_argument("--interactive", action="store_true",
                   help="be the person yourself: answer the robot's questions at the terminal")
    p.add_argument("--epsilon", type=float, default=None,
                   help="target failure level: refit the conformal threshold on the stored "
                   "calibration records at this level (default: the stored artifacts' level)")
    p.add_argument("--calibrate", action="store_true",
                   help="instead of the demo, regenerate data/calibration/ for the embedded model "
                   "(MCQA on sampled scenarios, conformal calibration, model hash)")
    p.set_defaults(run=run)


def run(args) -> int:
    from pydrake.geometry import Meshcat

    from planners.llm.backends import EmbeddedBackend, model_sha256
    from planners.llm.questions import help_question
    from knowno_drake import demo
    from knowno_drake.human import ConsoleHuman
    from knowno_drake.progress import progress_bar

    sha = model_sha256()
    if args.calibrate:
        with progress_bar("calibrate", demo.CALIBRATION_N * len(demo.SETTINGS)) as advance:
            demo.calibrate(EmbeddedBackend(), sha, epsilon=args.epsilon or demo.EPSILON, progress=advance)
        print(f"wrote the calibration for model {sha[:12]} to {demo.CALIBRATION_DIR}")
        return 0
    artifacts = demo.load_calibration(sha, epsilon=args.epsilon)
    out = Path(args.out)
    t0 = time.perf_counter()
    meshcat = Meshcat()
    if args.meshcat:
        print(f"live view: {meshcat.web_url()}")
    scenarios = demo.demo_scenarios()
    # A live progress bar would redraw over the questions typed at the terminal.
    bar = nullcontext(lambda n=1: None) if args.interactive else progress_bar("demo episodes", len(scenarios))
    with bar as advance:
        results = demo.run_demo(out, backend=EmbeddedBackend(), artifacts=artifacts, question=help_question,
                                meshcat=meshcat, human_factory=ConsoleHuman if args.interactive else None,
                                scenarios=scenarios, progress=advance)
    for r in results:
        print(f"{r.scenario.id}: {'asked' if r.asked else 'acted alone'}, plan success "
              f"{r.plan_success}, task success {r.task_success} -> {r.recording}")
    print(f"report: {out / 'report.md'} ({time.perf_counter() - t0:.0f} s)")
    return 0
