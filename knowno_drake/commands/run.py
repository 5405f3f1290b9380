"""``knowno run``: one KnowNo episode on a scene you describe, answered by you."""
from __future__ import annotations

STATIONS = ("tabletop", "bimanual", "kitchen")  # each station runs the setting of its name


def register(sub) -> None:
    from knowno_drake import demo
    from knowno_drake.commands import args as argtypes
    from knowno_drake.commands.demo import add_calibration_options

    p = sub.add_parser(
        "run", help="one episode on your own instruction and scene, asking you for help",
        description="Run one episode: the embedded LLM scores its options for your "
        "instruction in the scene you describe, conformal prediction (calibrated on the "
        "shipped records data/records/S-cal.jsonl) decides whether to act alone or to ask, "
        "and the executive carries out the action in the simulated station. By default the "
        "robot asks on a web page beside the live Meshcat scene (its URL is printed). "
        "Writes DIR/report.md, DIR/report.html and the episode's Meshcat recording. Plan "
        "and task success are judged only against --accept.",
        epilog="Example: knowno run --station bimanual --objects 'Coke can,mango' "
        "--instruction 'Put the soda in the bin.'")
    p.add_argument("--station", choices=STATIONS, required=True, help="which station (and setting)")
    p.add_argument("--instruction", type=argtypes.line_of_text, metavar="TEXT",
                   help="what you ask the robot to do (one line)")
    p.add_argument("--objects", type=argtypes.names, metavar="A,B,...",
                   help="the objects on the table, names from the setting's object table "
                   "(default: the station's default scene)")
    p.add_argument("--accept", metavar="ACTION", action="append",
                   help="an action you would accept, in the setting's words (e.g. 'put the "
                   "Coke can in the left bin'); repeat for several. Needed by --interactive "
                   "simulated; otherwise only judges success")
    argtypes.add_renamed(p, "--tasks", "--scenario", metavar="FILE",
                         help="instead of --instruction/--objects/--accept: a task file "
                         "(docs/design.md format); runs its entry --id, or its only entry")
    p.add_argument("--id", metavar="ID", help="which entry of --tasks")
    p.add_argument("--interactive", choices=demo.INTERACTIVE, default="web",
                   help="who answers the robot's questions: a help page beside the live "
                   "Meshcat scene (default), the terminal, or the simulated person (appendix A4)")
    p.add_argument("--out", default="out/run", metavar="DIR", help="directory for the report and recording (default: out/run)")
    p.add_argument("--seed", type=argtypes.seed, default=0, help="object placement and MCQA seed (default: 0)")
    add_calibration_options(p)
    argtypes.add_meshcat_host(p)
    p.set_defaults(run=run)


def scene_scenario(args):
    """The scenario ``args`` describe, validated like a scenario file's entry: InputError
    names the flag and the bad value."""
    from calibration.errors import InputError
    from planners.llm.grammar import parse_action
    from station.scenario import default_station_config
    from knowno_drake.scenarios import SETTINGS
    from knowno_drake.scenarios.base import Task
    from knowno_drake.scenarios.io import check_objects, read_tasks

    if args.tasks:
        if args.instruction or args.objects or args.accept:
            raise InputError("give either --tasks or --instruction/--objects/--accept", field="--tasks")
        scenarios = read_tasks(args.tasks, setting=args.station)
        chosen = [s for s in scenarios if args.id in (None, s.id)]
        if len(chosen) != 1:
            raise InputError(f"has {len(chosen)} entries{f' with id {args.id!r}' if args.id else ''}; "
                             "name one with --id", path=args.tasks, field="id")
        return chosen[0]
    if not args.instruction:
        raise InputError("needed (or --tasks FILE)", field="--instruction")
    module = SETTINGS[args.station]
    objects = check_objects(module, args.objects or [o.name for o in default_station_config(args.station).objects],
                            {}, name="--objects")
    acceptable = []
    for text in args.accept or []:
        a = parse_action(text, objects, module.PLACES, args.station)
        if a is None:
            raise InputError(f"{text!r} is not an action in this scene (objects: {', '.join(objects)}; "
                             f"places: {', '.join(module.PLACES) or 'the objects'})", field="--accept")
        acceptable.append(a.to_entry())
    if args.interactive == "simulated" and not acceptable:
        raise InputError("the simulated person needs to know what you would accept", field="--accept")
    return Task(id="run", setting=args.station, objects=objects, instruction=args.instruction,
                    acceptable=acceptable, category="yours")


def run(args) -> int:
    from knowno_drake.commands.demo import run_and_report

    scenario = scene_scenario(args)  # bad input fails before the LLM loads
    run_and_report(args, [(scenario, args.seed)], "episode",
                   title=f"One episode of knowno run on station {args.station}.",
                   inputs={"tasks": args.tasks})
    return 0
