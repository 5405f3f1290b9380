"""LoRA fine-tuning of the embedded Gemma 3 270M for per-option scoring, on the CPU.

The base is the packaged GGUF, dequantised to fp32 by transformers; tokens come from
llama.cpp's own tokenizer, so training sees exactly the ids deployment decodes. Each step
takes ``decisions_per_step`` decisions (a scene's candidates share its KV cache and form
one right-padded batch), reads the last hidden state of each candidate prompt and trains the two-way softmax over
the " Yes" / " No" logits against the target (cross-entropy). Only those two rows of the
262k-token output layer are computed.

A run directory holds ``config.json``, ``checkpoint.pt`` (LoRA weights, optimiser, step;
written atomically every ``checkpoint_every`` steps) and, at the end, the adapter as GGUF
(``export``) with its card ``adapter.json``. Rerunning the same command resumes; a run
directory made with another config is refused.
"""
from __future__ import annotations

import json
import math
import os
import random
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

from calibration.errors import InputError
from knowno_drake.finetune.examples import Decision, data_sha256, make_decisions
from planners.llm.option_scores import answers

TARGET_MODULES = ("q_proj", "k_proj", "v_proj", "o_proj", "gate_proj", "up_proj", "down_proj")


@dataclass(frozen=True)
class TrainConfig:
    """Everything that determines a fine-tuning run (saved in ``config.json``)."""

    settings: tuple[str, ...] = ("tabletop", "sorting", "bimanual", "kitchen")
    n_per_setting: int = 600
    seed: int = 1000  # sampler seed, a training seed (scenarios.seeds)
    epochs: int = 1
    decisions_per_step: int = 2
    lr: float = 3e-4
    warmup_steps: int = 20
    rank: int = 16
    alpha: float = 32.0
    dropout: float = 0.05
    target_modules: tuple[str, ...] = TARGET_MODULES
    threads: int = 1
    checkpoint_every: int = 25
    model_sha256: str = ""
    # Which prompts: "options" (the shipped planner) or "scene" (planners.llm.scene).
    formulation: str = "options"
    # Soft targets: 1 - s/2 for acceptable, s/2 for the rest (0: hard targets).
    label_smoothing: float = 0.0
    # A GGUF adapter to start from (its sha256 beside it), empty: a fresh LoRA.
    init_adapter: str = ""
    init_adapter_sha256: str = ""
    extra: dict = field(default_factory=dict)

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=2, sort_keys=True)


class Tokenizer:
    """llama.cpp's tokenizer of the GGUF (vocabulary only): the ids deployment decodes."""

    def __init__(self, model_path: str):
        from llama_cpp import Llama
        from llama_cpp._utils import suppress_stdout_stderr

        with suppress_stdout_stderr(disable=False):
            self._llm = Llama(model_path=model_path, vocab_only=True, verbose=False)

    def __call__(self, text: str, bos: bool = True) -> list[int]:
        return self._llm.tokenize(text.encode("utf-8"), add_bos=bos, special=False)

    def answer_ids(self) -> tuple[int, int]:
        """Token ids of " Yes" and " No"."""
        ids = [self(f" {a}", bos=False) for a in answers()]
        if any(len(i) != 1 for i in ids):
            raise InputError(f"answers {answers()} are not single tokens of this model",
                             field="option_answers")
        return ids[0][0], ids[1][0]


def load_base(model_path: str, threads: int):
    """The GGUF as a transformers model in fp32 (about 2 minutes), ready for peft."""
    import torch
    from transformers import AutoModelForCausalLM

    torch.set_num_threads(threads)
    path = Path(model_path)
    model = AutoModelForCausalLM.from_pretrained(str(path.parent), gguf_file=path.name,
                                                 dtype=torch.float32)
    # A GGUF-loaded model carries a quantisation config that peft and saving trip over.
    model.config.quantization_config = None
    if hasattr(model, "hf_quantizer"):
        model.hf_quantizer = None
    return model


def with_lora(model, config: TrainConfig):
    from peft import LoraConfig, get_peft_model

    return get_peft_model(model, LoraConfig(
        r=config.rank, lora_alpha=config.alpha, lora_dropout=config.dropout,
        target_modules=list(config.target_modules), bias="none", task_type="CAUSAL_LM"))


class YesNoScorer:
    """Yes/no logits of a batch of prompts from a (peft-wrapped) causal LM."""

    def __init__(self, model, tokenizer: Tokenizer):
        import torch

        self.model, self.tokenize = model, tokenizer
        yes, no = tokenizer.answer_ids()
        self._rows = torch.tensor([yes, no])
        self._softcap = getattr(model.config, "final_logit_softcapping", None)

    def _causal_lm(self):
        m = self.model
        return m.get_base_model() if hasattr(m, "get_base_model") else m

    def logits(self, decision: Decision):
        """(candidates, 2) logits of " Yes" and " No" after each candidate's prompt.

        The scene is run once and its KV cache shared by the candidates (right-padded: a
        causal model never attends to the padding), so each decision runs its scene once."""
        import torch

        prefix = self.tokenize(decision.scene)
        queries = [self.tokenize(q, bos=False) for q in decision.queries]
        if any(prefix + q != self.tokenize(decision.scene + text)
               for q, text in zip(queries, decision.queries)):
            raise ValueError(f"{decision.scenario_id}: the scene and a query do not tokenize "
                             "apart, so the shared prefix would change the tokens")
        lm = self._causal_lm()
        cache = lm.model(input_ids=torch.tensor([prefix]), use_cache=True).past_key_values
        cache.batch_repeat_interleave(len(queries))
        batch = torch.zeros((len(queries), max(map(len, queries))), dtype=torch.long)
        for i, row in enumerate(queries):
            batch[i, : len(row)] = torch.tensor(row)
        hidden = lm.model(input_ids=batch, past_key_values=cache).last_hidden_state
        last = hidden[torch.arange(len(queries)), torch.tensor([len(q) - 1 for q in queries])]
        out = last @ lm.lm_head.weight[self._rows].T
        if self._softcap:
            out = torch.tanh(out / self._softcap) * self._softcap
        return out

    def p_yes(self, decision: Decision) -> list[float]:
        import torch

        with torch.no_grad():
            probs = torch.softmax(self.logits(decision), dim=-1)[:, 0]
        return [float(p) for p in probs]


def decision_loss(scorer: YesNoScorer, decision: Decision, label_smoothing: float = 0.0):
    """Mean cross-entropy of the yes/no answers of one decision's candidates."""
    import torch

    logits = scorer.logits(decision)
    labels = torch.tensor([0 if t else 1 for t in decision.targets])  # index 0 is " Yes"
    return torch.nn.functional.cross_entropy(logits, labels, label_smoothing=label_smoothing)


def training_decisions(config: TrainConfig) -> list[Decision]:
    """The decisions ``config`` trains on (its formulation's examples)."""
    if config.formulation == "scene":
        from knowno_drake.finetune.scene_examples import make_scene_decisions

        return make_scene_decisions(list(config.settings), config.n_per_setting, config.seed)
    return make_decisions(list(config.settings), config.n_per_setting, config.seed)


def _lr_at(step: int, total: int, config: TrainConfig) -> float:
    """Linear warm-up, then cosine decay to a tenth of the peak."""
    if step < config.warmup_steps:
        return config.lr * (step + 1) / config.warmup_steps
    done = (step - config.warmup_steps) / max(1, total - config.warmup_steps)
    return config.lr * (0.1 + 0.9 * 0.5 * (1 + math.cos(math.pi * min(1.0, done))))


def _save_checkpoint(path: Path, model, optimizer, step: int, losses: list[float],
                     train_s: float) -> None:
    import torch
    from peft import get_peft_model_state_dict

    tmp = path.with_suffix(".tmp")
    torch.save({"lora": get_peft_model_state_dict(model), "optimizer": optimizer.state_dict(),
                "step": step, "losses": losses, "train_s": train_s}, tmp)
    os.replace(tmp, path)


def check_run_dir(run_dir: Path, config: TrainConfig) -> None:
    """Write ``config.json``, or refuse a run directory made with another config."""
    run_dir.mkdir(parents=True, exist_ok=True)
    path = run_dir / "config.json"
    if path.exists():
        if json.loads(path.read_text()) != json.loads(config.to_json()):
            raise InputError("this run directory was made with another config; use a new "
                             "--out or the same options", path=str(path))
    else:
        path.write_text(config.to_json() + "\n")


def train(config: TrainConfig, model_path: str, run_dir: Path,
          progress: Callable[[int], None] = lambda n=1: None,
          on_start: Callable[[int, int], None] = lambda total, done: None,
          budget_s: float | None = None) -> dict:
    """Train (or resume) in ``run_dir``; returns a summary with the loss curve and timings.

    ``budget_s``: stop after this much training time (at a checkpoint) and return the model
    as it is; the same command resumes from there later."""
    import torch
    from peft import set_peft_model_state_dict

    check_run_dir(run_dir, config)
    decisions = training_decisions(config)
    order = []
    for epoch in range(config.epochs):
        shuffled = list(range(len(decisions)))
        random.Random(config.seed * 100 + epoch).shuffle(shuffled)
        order += shuffled
    steps = [order[i: i + config.decisions_per_step]
             for i in range(0, len(order), config.decisions_per_step)]
    t0 = time.perf_counter()
    model = with_lora(load_base(model_path, config.threads), config)
    if config.init_adapter:
        from knowno_drake.finetune.export import load_adapter

        load_adapter(model, Path(config.init_adapter))
    load_s = time.perf_counter() - t0
    scorer = YesNoScorer(model, Tokenizer(model_path))
    optimizer = torch.optim.AdamW([p for p in model.parameters() if p.requires_grad],
                                  lr=config.lr, weight_decay=0.0)
    ckpt, start, losses, before_s = run_dir / "checkpoint.pt", 0, [], 0.0
    if ckpt.exists():
        state = torch.load(ckpt, weights_only=True)
        set_peft_model_state_dict(model, state["lora"])
        optimizer.load_state_dict(state["optimizer"])
        start, losses, before_s = state["step"], state["losses"], state.get("train_s", 0.0)
    on_start(len(steps), start)
    torch.manual_seed(config.seed)
    model.train()
    t1 = time.perf_counter()

    def elapsed() -> float:  # training time over every run of this directory
        return before_s + time.perf_counter() - t1
    step = start
    for step in range(start, len(steps)):
        if budget_s is not None and time.perf_counter() - t1 > budget_s:
            _save_checkpoint(ckpt, model, optimizer, step, losses, elapsed())
            break
        for group in optimizer.param_groups:
            group["lr"] = _lr_at(step, len(steps), config)
        optimizer.zero_grad()
        loss = sum(decision_loss(scorer, decisions[i], config.label_smoothing)
                   for i in steps[step]) / len(steps[step])
        loss.backward()
        optimizer.step()
        losses.append(loss.item())
        progress(1)
        if (step + 1) % config.checkpoint_every == 0 or step + 1 == len(steps):
            _save_checkpoint(ckpt, model, optimizer, step + 1, losses, elapsed())
    else:
        step = len(steps)
    model.eval()
    examples = sum(len(decisions[i].queries) for s in steps[:step] for i in s)
    return {"model": model, "scorer": scorer, "decisions": len(decisions),
            "data_sha256": data_sha256(decisions), "steps": len(steps), "steps_done": step,
            "losses": losses,
            "load_s": load_s, "train_s": elapsed(), "examples": examples}
