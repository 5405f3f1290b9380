"""``knowno finetune``: LoRA fine-tuning of the embedded model for per-option scoring."""
from __future__ import annotations

import argparse
from contextlib import ExitStack
import json
import math
import os
import shutil
import time
from pathlib import Path

from calibration.atomic import atomic_write, check_output, read_text
from calibration.errors import InputError

STEPS_MAX = 1_000_000  # --n-per-setting, --epochs, --rank: far beyond a CPU run
# The gate an adapter passes before --install makes it the shipped default, from the
# figures every run measures: it trained all its steps, and the mean loss of its last 25
# steps is at most LOSS_RATIO_MAX of its first 25's (the shipped run: 0.618 -> 0.154).
LOSS_RATIO_MAX = 0.5


def register(sub) -> None:
    from knowno_drake.commands import args as argtypes
    from knowno_drake.finetune.train import TrainConfig

    d, count = TrainConfig(), argtypes.integer(1, STEPS_MAX, "STEPS_MAX")
    p = sub.add_parser(
        "finetune", help="fine-tune the embedded LLM (LoRA, CPU) for per-option scoring",
        description="Fine-tune the packaged Gemma 3 270M with LoRA on yes/no examples made by "
        "the scenario samplers (all settings, training seeds only, held-out phrasings "
        "excluded), then export the adapter as GGUF with its card (adapter.json). Rerunning "
        "the same command resumes from the last checkpoint. Needs the 'train' extra: "
        "pip install -e '.[train]'.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--out", required=True, help="run directory (config, checkpoint, adapter)")
    p.add_argument("--n-per-setting", type=count, default=d.n_per_setting,
                   help="training scenarios per setting")
    p.add_argument("--epochs", type=count, default=d.epochs,
                   help="passes over the training decisions")
    p.add_argument("--seed", type=argtypes.seed, default=d.seed,
                   help="sampler seed (must be a training seed, see scenarios/seeds.py)")
    p.add_argument("--lr", type=argtypes.number(0, 1, "at most 1"), default=d.lr,
                   help="peak learning rate")
    p.add_argument("--rank", type=count, default=d.rank, help="LoRA rank")
    p.add_argument("--threads", type=argtypes.integer(1, argtypes.THREADS_MAX, "THREADS_MAX"),
                   default=d.threads, help="torch threads")
    p.add_argument("--budget-minutes", type=argtypes.integer(0, STEPS_MAX, "STEPS_MAX"),
                   default=None,
                   help="stop training after this many minutes and export the adapter as it "
                   "is (rerun without it to finish; 0 exports the last checkpoint)")
    p.add_argument("--formulation", choices=("options", "scene"), default=d.formulation,
                   help="options: the shipped planner's prompts; scene: planners.llm.scene's "
                   "(its own adapter, knowno-gemma3-270m-scene.lora.gguf)")
    p.add_argument("--label-smoothing", type=argtypes.number(0, 1, "at most 1"),
                   default=d.label_smoothing,
                   help="soft targets: 1 - s/2 for acceptable candidates, s/2 for the rest")
    p.add_argument("--init-adapter", default=None,
                   help="start from this GGUF adapter (same rank) instead of a fresh LoRA")
    p.add_argument("--install", action="store_true",
                   help="copy the adapter and its card into the package (the shipped default "
                   "for options, the scene formulation's adapter for scene), if the run passed the "
                   "gate: all its steps trained, and the loss of the last 25 steps at most "
                   f"{LOSS_RATIO_MAX:g} x that of the first 25")
    p.set_defaults(run=run)


def install_refusal(card: dict) -> str | None:
    """Why the adapter of ``card`` may not be installed (its figures), or None: it passed."""
    first, last = card["loss_first_25"], card["loss_last_25"]
    problems = []
    if card["steps_done"] < card["steps"]:
        problems.append(f"it trained {card['steps_done']} of {card['steps']} steps")
    if not (math.isfinite(first) and math.isfinite(last) and 0 < first and last <= LOSS_RATIO_MAX * first):
        problems.append(f"its loss went {first:.3f} -> {last:.3f} (the gate: at most "
                        f"{LOSS_RATIO_MAX:g} x the first)")
    return "; ".join(problems) or None


def check_run_contents(run_dir: Path) -> None:
    """What a run directory already holds is sound, before any work: ``config.json`` a JSON
    object, ``checkpoint.pt`` tensors and plain values only (torch's weights_only loader:
    a planted file cannot run code)."""
    import pickle

    import torch

    from calibration.records import parse_json_line

    config = run_dir / "config.json"
    if os.path.lexists(config):
        text = read_text(config, "run config")
        if not isinstance(parse_json_line(text, path=str(config)), dict):
            raise InputError("the run config is not a JSON object; use a new --out",
                             path=str(config))
    checkpoint = run_dir / "checkpoint.pt"
    if os.path.lexists(checkpoint):
        try:
            state = torch.load(checkpoint, weights_only=True)
            if not (isinstance(state, dict) and {"lora", "optimizer", "step", "losses"} <= set(state)):
                raise ValueError("not a checkpoint of this trainer")
        except (OSError, EOFError, RuntimeError, ValueError, pickle.UnpicklingError) as e:
            reason = str(e).splitlines()[0][:80] if str(e) else type(e).__name__
            raise InputError(f"not a checkpoint this trainer can resume from ({reason}); "
                             "delete it or use a new --out", path=str(checkpoint)) from None


def run(args) -> int:
    try:
        import peft  # noqa: F401
        import torch  # noqa: F401
        import transformers  # noqa: F401
    except ImportError as e:
        raise InputError(f"the train extra is not installed ({e.name} missing): "
                         "pip install -e '.[train]'", field="finetune") from None
    from knowno_drake.finetune.export import export_adapter
    from knowno_drake.finetune.train import TrainConfig, train
    from knowno_drake.progress import progress_bar
    from knowno_drake.provenance import code_version
    from knowno_drake.scenarios.seeds import check_seed
    from planners.llm.backends import (SCENE_ADAPTER, SHIPPED_ADAPTER, adapter_card,
                                       model_sha256, packaged_model_path)

    check_seed(args.seed, training=True)
    if args.init_adapter and not Path(args.init_adapter).is_file():
        raise InputError(f"no adapter file {args.init_adapter}", field="init-adapter")
    shipped = SCENE_ADAPTER if args.formulation == "scene" else SHIPPED_ADAPTER
    card_name = adapter_card(shipped).name
    run_dir = check_output(args.out, directory=True,
                           writes=("config.json", "checkpoint.pt", shipped.name, card_name))
    if args.install:
        for installed in (shipped, adapter_card(shipped)):
            check_output(installed, option="--install")
    check_run_contents(run_dir)
    model_path = packaged_model_path()
    config = TrainConfig(n_per_setting=args.n_per_setting, epochs=args.epochs, seed=args.seed,
                         lr=args.lr, rank=args.rank, threads=args.threads,
                         model_sha256=model_sha256(model_path), formulation=args.formulation,
                         label_smoothing=args.label_smoothing,
                         init_adapter=str(Path(args.init_adapter).resolve())
                         if args.init_adapter else "",
                         init_adapter_sha256=model_sha256(args.init_adapter)
                         if args.init_adapter else "")
    code = code_version()  # the code that trains, before anyone commits during the run
    t0 = time.perf_counter()
    budget = None if args.budget_minutes is None else args.budget_minutes * 60
    with ExitStack() as stack:  # the bar opens once train() knows how many steps there are
        bar = {}

        def on_start(total: int, done: int) -> None:
            bar["advance"] = stack.enter_context(progress_bar("fine-tuning", total))
            bar["advance"](done)

        result = train(config, model_path, run_dir, progress=lambda n=1: bar["advance"](n),
                       on_start=on_start, budget_s=budget)
    adapter = export_adapter(result["model"], config.alpha, run_dir / shipped.name)
    losses = result["losses"]
    card = {"adapter": adapter.name, "adapter_sha256": model_sha256(adapter),
            "base_model_sha256": config.model_sha256, "config": json.loads(config.to_json()),
            "decisions": result["decisions"], "data_sha256": result["data_sha256"],
            "steps": result["steps"], "steps_done": result["steps_done"],
            "loss_first_25": sum(losses[:25]) / max(1, len(losses[:25])),
            "loss_last_25": sum(losses[-25:]) / max(1, len(losses[-25:])),
            "model_load_s": round(result["load_s"], 1), "train_s": round(result["train_s"], 1),
            "wall_s": round(time.perf_counter() - t0, 1),
            "s_per_example": round(result["train_s"] / max(1, result["examples"]), 3),
            "created_by": code}
    card_path = run_dir / card_name
    with atomic_write(card_path) as f:
        f.write(json.dumps(card, indent=2) + "\n")
    print(f"trained {result['steps_done']} of {result['steps']} steps on "
          f"{result['decisions']} decisions: loss "
          f"{card['loss_first_25']:.3f} -> {card['loss_last_25']:.3f}; wrote {adapter}")
    if args.install:
        refusal = install_refusal(card)
        if refusal:
            raise InputError(f"not installed: the adapter did not pass the gate: {refusal} "
                             f"(it is in {adapter})", field="install")
        for src, dst in ((adapter, shipped), (card_path, adapter_card(shipped))):
            tmp = dst.with_name(dst.name + ".tmp")
            shutil.copyfile(src, tmp)
            os.replace(tmp, dst)
        print(f"installed as the shipped adapter: {shipped}")
    return 0
