"""``knowno mcqa``: one decision of the KnowNo planner, shown as a table."""
from __future__ import annotations

import argparse
import dataclasses
import json

from knowno_drake.commands import args as argtypes
from knowno_drake.commands.score import add_backend_args, backend_from_args


def add_formulation_arg(p: argparse.ArgumentParser) -> None:
    """``--formulation``: how options are made and scored (shared by the commands that
    score)."""
    from planners.llm.mcqa import FORMULATIONS

    p.add_argument("--formulation", default="options", choices=FORMULATIONS,
                   help="options: P(yes) of each option on its own (the fine-tuned default); "
                   "letters: the paper's MCQA letter probabilities; letters-cyclic: letters "
                   "averaged over the 5 cyclic label assignments (5 prompts); scene: every "
                   "grammar action scored with the objects' facts in the prompt, on its own "
                   "adapter")


def register(sub) -> None:
    p = sub.add_parser(
        "mcqa", help="show the options, label scores and parsed actions for one scene",
        description="Run KnowNo's multiple-choice planning for one scene and instruction: the "
        "four options (LLM-generated or grounded in the setting's action grammar) plus 'an "
        "option not listed here', the LLM's scores and the parsed actions. "
        "With --artifact, also the conformal prediction set and the help question.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--setting", required=True,
                   choices=("tabletop", "sorting", "bimanual", "kitchen"), help="the embodiment")
    p.add_argument("--objects", required=True, type=argtypes.names,
                   help='comma-separated objects of the setting, each once, e.g. "Coke,Pepsi,apple"')
    p.add_argument("--instruction", required=True, type=argtypes.line_of_text,
                   help="what the person asks for (one line)")
    p.add_argument("--places", default=None, type=argtypes.names,
                   help="comma-separated places of the setting; omitted: all its places")
    p.add_argument("--history", action="append", default=[], type=argtypes.line_of_text,
                   help="an action already done, as text (repeat for several)")
    p.add_argument("--seed", type=argtypes.seed, default=0, help="seed of the option order")
    p.add_argument("--options-mode", choices=("grounded", "generate"), default="grounded",
                   help="grounded: grammar actions ranked by the LLM; generate: LLM-written")
    add_formulation_arg(p)
    p.add_argument("--baselines", nargs="?", const="all", default="none", metavar="LIST",
                   type=argtypes.baselines,
                   help="also compute these baselines: a comma list of ensemble, prompt, "
                   "binary, rawprob, perplexity, or 'all' (the value when the flag is given alone)")
    p.add_argument("--artifact", default=None,
                   help="calibration artifact (JSON) to form the prediction set and question")
    p.add_argument("--json", action="store_true",
                   help="print the whole result (prompt, options, actions, scores) as JSON")
    add_backend_args(p)
    p.set_defaults(run=run)


def _show(action) -> str:
    arm = f" ({action.arm} arm)" if action.arm else ""
    return f"{' + '.join(action.objects)} -> {action.target}{arm}"


def check_scene(args) -> None:
    """--objects and --places as scenario files are checked: names of the setting, each once."""
    from knowno_drake.scenarios import get_setting
    from knowno_drake.scenarios.io import check_objects, check_places

    module = get_setting(args.setting)
    check_objects(module, args.objects, {})
    if args.places is not None:
        check_places(module, args.places, {})


def run(args) -> int:
    from rich.console import Console
    from rich.table import Table

    from calibration.atomic import reading
    from calibration.conformal import CalibrationArtifact
    from calibration.methods import decide, scores_of
    from planners.llm.mcqa import parse_baselines, run_mcqa

    safe = argtypes.markup_safe
    check_scene(args)
    baselines = parse_baselines(args.baselines)
    artifact = None
    if args.artifact:
        with reading(args.artifact, "calibration artifact"):
            artifact = CalibrationArtifact.load(args.artifact)
    facts = None
    if args.formulation == "scene":  # its own adapter, and the station's facts
        from knowno_drake.scene_facts import scene_facts
        from planners.llm.scene import scene_adapter

        facts = scene_facts(args.setting, args.objects)
        args.adapter_path = scene_adapter(args.backend, args.adapter_path)
    console = Console()
    with console.status("loading the LLM and scoring..."):
        result = run_mcqa(backend_from_args(args), setting=args.setting, facts=facts,
                          objects=args.objects, instruction=args.instruction,
                          places=args.places, history=args.history, seed=args.seed,
                          options_mode=args.options_mode, formulation=args.formulation,
                          baselines=baselines)
    if args.json:
        print(json.dumps(dataclasses.asdict(result), allow_nan=False))
        return 0
    table = Table(title=safe(f"{args.setting}: {args.instruction}"))
    extra_cols = [c for c in ("ensemble", "rawprob", "perplexity")
                  if getattr(result, c) is not None]
    for col in ("label", "option", "score", "action", *extra_cols):
        table.add_column(col)
    for label, text in result.options.items():
        action = result.actions[label]
        table.add_row(safe(label), safe(text), f"{result.scores[label]:.3f}",
                      safe(_show(action)) if action else "(not executable: ask)",
                      *(f"{getattr(result, c)[label]:.3f}" for c in extra_cols))
    console.print(table)
    for name in ("prompt_set", "binary"):
        if getattr(result, name) is not None:
            console.print(f"{name}: {safe(getattr(result, name))}")
    if artifact:
        d = decide(scores_of(result, artifact.score_field), artifact, result.actions)
        console.print(f"prediction set (qhat={artifact.qhat:.4g}): {safe(list(d.set))}")
        if d.help:
            console.print(f"asks ({safe(d.why)}): {safe(result.question(list(d.set)))}")
        else:
            console.print(f"acts alone on {safe(d.chosen)} ({safe(d.why)})")
    return 0
