"""``knowno demo``: KnowNo episodes in the tabletop, bimanual and kitchen stations, with a report."""
from __future__ import annotations

import time
from contextlib import nullcontext
from pathlib import Path


EPISODES_MAX = 20  # per setting: each episode is a physics simulation of ~10 s


def register(sub) -> None:
    from knowno_drake import demo
    from knowno_drake.commands import args as argtypes

    p = sub.add_parser(
        "demo", help="run KnowNo episodes through the stations' physics and write a report",
        description="Run a few episodes with the embedded LLM and its shipped fine-tuned "
        "adapter: the planner scores its options, builds the conformal prediction set "
        "(calibrated on the shipped records data/records/S-cal.jsonl), acts when the set is "
        "one option and asks otherwise (a simulated person answers, or you with "
        "--interactive); the executive plans and runs the motion in the simulated station. "
        "The episodes are the first scenarios of each setting's sampler at the demo seed. "
        "Writes DIR/report.md, DIR/report.html (opens offline, recordings embedded) and one "
        "self-contained Meshcat HTML recording per episode.")
    p.add_argument("--out", default="out/demo", metavar="DIR",
                   help="directory for the reports and the recordings (default: out/demo)")
    p.add_argument("--meshcat", action="store_true",
                   help="also serve a live Meshcat view while the episodes run (its URL is printed)")
    p.add_argument("--interactive", nargs="?", const="console", default="simulated",
                   choices=demo.INTERACTIVE,
                   help="who answers the robot's questions: 'web' serves a help page beside the "
                   "live Meshcat scene (its URL is printed) where you click an option or type "
                   "another action; 'console' (the value of a bare --interactive) asks at the "
                   "terminal; 'simulated' (default) is the person of the paper's appendix A4")
    add_calibration_options(p)
    argtypes.add_meshcat_host(p)
    p.add_argument("--episodes", type=argtypes.integer(1, EPISODES_MAX, "EPISODES_MAX"),
                   default=demo.EPISODES_PER_SETTING,
                   help=f"episodes per setting (tabletop, bimanual, kitchen; default: {demo.EPISODES_PER_SETTING})")
    p.set_defaults(run=run)


def add_calibration_options(p) -> None:
    """``--epsilon``, ``--delta`` and ``--formulation`` of the planner calibrated on the
    shipped records (demo, run)."""
    from knowno_drake import demo
    from knowno_drake.commands import args as argtypes

    p.add_argument("--formulation", choices=demo.FORMULATIONS, default="options",
                   help="the planner: 'options' (the default; calibrated on "
                   "data/records/S-cal.jsonl) or 'scene' (every grammar action scored with "
                   "the objects' facts, on its own adapter; calibrated on "
                   "data/records/S-cal-scene.jsonl)")
    p.add_argument("--epsilon", type=argtypes.level, default=demo.EPSILON,
                   help=f"target failure level: task success 1-epsilon (default: {demo.EPSILON})")
    p.add_argument("--delta", type=argtypes.level, default=demo.DELTA,
                   help=f"with probability 1-delta over the calibration records (default: {demo.DELTA})")


def run(args) -> int:
    from knowno_drake import demo

    run_and_report(args, demo.demo_scenarios(args.episodes), "demo episodes")
    return 0


def run_and_report(args, scenarios, bar_title: str, title: str | None = None,
                   inputs: dict | None = None) -> None:
    """Run ``scenarios`` on the embedded LLM calibrated at ``args.epsilon``/``args.delta``,
    asking as ``args.interactive`` says; write the reports in ``args.out`` (checked first,
    against ``inputs``: what each input file is -> its path) and print the results
    (``knowno demo`` and ``knowno run``)."""
    from calibration.atomic import check_output
    from knowno_drake import demo
    from knowno_drake.report import REPORTS

    check_output(args.out, directory=True, inputs=inputs,
                 writes=REPORTS + tuple(demo.recording_name(i, s) for i, (s, _) in enumerate(scenarios, 1)))
    from planners.llm.backends import backend_for, backend_config
    from planners.llm.questions import help_question
    from planners.llm.scene import SCENE, scene_backend
    from station.viewer import new_meshcat

    config = backend_config("embedded")
    backend = backend_for(scene_backend(config) if args.formulation == SCENE else config)
    artifacts = demo.load_calibration(backend.describe(), epsilon=args.epsilon, delta=args.delta,
                                      formulation=args.formulation)
    out, t0, meshcat = Path(args.out), time.perf_counter(), new_meshcat(args.meshcat_host)
    if getattr(args, "meshcat", False):
        print(f"live view: {meshcat.web_url()}")
    with demo.asking(args.interactive, meshcat) as human_factory, \
            progress_bar_unless_console(args.interactive, bar_title, len(scenarios)) as advance:
        results = demo.run_demo(out, backend=backend, artifacts=artifacts, question=help_question,
                                meshcat=meshcat, human_factory=human_factory,
                                scenarios=scenarios, progress=advance, title=title,
                                formulation=args.formulation)
    print_results(results, out, t0)
def progress_bar_unless_console(interactive: str, title: str, total: int):
    """A progress bar, except when the person types at the terminal (it would redraw over
    the questions)."""
    from knowno_drake.progress import progress_bar

    return nullcontext(lambda n=1: None) if interactive == "console" else progress_bar(title, total)


def print_results(results, out: Path, t0: float) -> None:
    from knowno_drake.report import success

    for r in results:
        print(f"{r.task.id}: {'asked' if r.asked else 'acted alone'}, plan success "
              f"{success(r, r.plan_success)}, task success {success(r, r.task_success)} -> {r.recording}")
    print(f"report: {out / 'report.html'} and report.md ({time.perf_counter() - t0:.0f} s)")
