"""Fine-tuning with the real pipeline: the packaged Gemma 3 270M in torch, LoRA, the GGUF
export loaded by llama.cpp, and the shipped adapter against the bare model on wordings it
never trained on."""
from __future__ import annotations

import dataclasses
import json
import math

import pytest

from calibration.errors import InputError
from knowno_drake.finetune.examples import make_decisions
from knowno_drake.finetune.export import export_adapter, load_adapter
from knowno_drake.finetune.train import TrainConfig, check_run_dir, decision_loss, train
from knowno_drake.human import acceptable_labels
from knowno_drake.scenarios import SETTINGS, sample
from knowno_drake.scenarios.phrasings import HELDOUT_TEMPLATES, heldout
from knowno_drake.scenarios.seeds import SEEDS, check_seed
from planners.llm.backends import SHIPPED_ADAPTER, EmbeddedBackend, packaged_model_path
from planners.llm.mcqa import run_mcqa
from planners.llm.option_scores import answers

# Two steps on one kitchen decision (its scene and its eight candidates).
CONFIG = TrainConfig(settings=("kitchen",), n_per_setting=1, epochs=2, decisions_per_step=1,
                     lr=1e-3, warmup_steps=1, checkpoint_every=1, model_sha256="test")


@pytest.fixture(scope="module")
def trained(tmp_path_factory, gguf_read_once):
    run_dir = tmp_path_factory.mktemp("finetune")
    return run_dir, train(CONFIG, packaged_model_path(), run_dir)


def test_two_steps_lower_the_loss_on_their_slice(trained):
    run_dir, result = trained
    model, scorer = result["model"], result["scorer"]
    decisions = make_decisions(list(CONFIG.settings), CONFIG.n_per_setting, CONFIG.seed)
    assert result["steps"] == 2 and len(result["losses"]) == 2
    with model.disable_adapter():
        before = sum(decision_loss(scorer, d).item() for d in decisions)
    after = sum(decision_loss(scorer, d).item() for d in decisions)
    assert after < before
    assert (run_dir / "checkpoint.pt").is_file() and json.loads(
        (run_dir / "config.json").read_text())["lr"] == CONFIG.lr


def test_run_directory_of_another_config_is_refused(trained):
    run_dir, _ = trained
    config = (run_dir / "config.json").read_bytes()
    with pytest.raises(InputError, match="another config"):
        check_run_dir(run_dir, dataclasses.replace(CONFIG, lr=1e-4))
    assert (run_dir / "config.json").read_bytes() == config


def test_exported_adapter_matches_torch_in_llama_cpp(trained, tmp_path):
    """The GGUF adapter changes llama.cpp's P(yes) as the LoRA changes torch's. The bare
    models already differ by up to ~0.03 (llama.cpp quantises activations in its Q4
    kernels), so each P(yes) must agree within 0.05 and move by the same amount within 0.05,
    where the two steps move some by more than 0.3."""
    _, result = trained
    model, scorer = result["model"], result["scorer"]
    path = export_adapter(model, CONFIG.alpha, tmp_path / "adapter.gguf")
    tuned, bare = EmbeddedBackend(adapter_path=path), EmbeddedBackend()
    yes, no = answers()
    decisions = make_decisions(["kitchen", "tabletop", "bimanual"], 1, 1999)
    for d in decisions:
        torch_ft = scorer.p_yes(d)
        with model.disable_adapter():
            torch_base = scorer.p_yes(d)
        llama = [[math.exp(lp[yes]) / (math.exp(lp[yes]) + math.exp(lp[no]))
                  for lp in b.suffix_label_logprobs(d.scene, d.queries, [yes, no])]
                 for b in (tuned, bare)]
        for t_ft, t_base, l_ft, l_base in zip(torch_ft, torch_base, *llama):
            assert abs(t_ft - l_ft) < 0.05
            assert abs((t_ft - t_base) - (l_ft - l_base)) < 0.05
        # a change far above the tolerance, so a misplaced or misscaled tensor would show
        assert max(abs(a - b) for a, b in zip(torch_ft, torch_base)) > 0.3
    tuned.close()
    bare.close()


def test_training_refuses_seeds_of_other_purposes():
    for purpose in ("calibration", "test", "validation", "demo"):
        with pytest.raises(InputError, match="not a training seed"):
            make_decisions(["kitchen"], 1, SEEDS[purpose].start)
    with pytest.raises(InputError, match="reserved for knowno finetune"):
        check_seed(SEEDS["train"].start, training=False)


def test_training_decisions_skip_held_out_phrasings_and_label_candidates():
    decisions = make_decisions(list(SETTINGS), 30, SEEDS["train"].start)
    drawn = {s.id: s for setting in SETTINGS for s in sample(setting, 200, SEEDS["train"].start)}
    assert len(decisions) == 30 * len(SETTINGS)
    assert not any(heldout(drawn[d.scenario_id].meta["phrasing"]) for d in decisions)
    assert all(len(d.queries) == len(d.targets) >= 2 for d in decisions)
    assert sum(any(d.targets) for d in decisions) > 0.8 * len(decisions)
    sorting = [d for d in decisions if d.setting == "sorting"]
    assert any("already done" in d.scene for d in sorting)  # later steps carry their history


PER_SETTING = 4


def heldout_scenarios(setting: str) -> list:
    """The first PER_SETTING validation scenarios whose wording was never trained on: held-out
    phrasings, and in kitchen half of them from the two held-out templates."""
    drawn = [s for s in sample(setting, 40, SEEDS["validation"].start) if heldout(s.meta["phrasing"])]
    whole = [s for s in drawn if s.meta["phrasing"].rsplit("/", 1)[0] in HELDOUT_TEMPLATES]
    if not whole:
        return drawn[:PER_SETTING]
    rest = [s for s in drawn if s not in whole]
    return rest[:PER_SETTING // 2] + whole[:PER_SETTING - PER_SETTING // 2]


def test_the_shipped_adapter_beats_the_bare_model_on_held_out_wordings(tuned_backend, base_backend):
    """Top-1 (the highest-scored label is acceptable) on 16 held-out scenarios, both sides
    scored alike (the options formulation), so the difference is the adapter's: measured on
    these, 12 of 16 hits against 6; the test needs a lead of 4 (docs/results/accuracy.md
    measures 30 per setting)."""
    hits = {"tuned": 0, "bare": 0}
    for setting, module in SETTINGS.items():
        for s in heldout_scenarios(setting):
            for name, backend in (("tuned", tuned_backend), ("bare", base_backend)):
                r = run_mcqa(backend, setting=setting, objects=list(s.objects),
                             instruction=s.instruction, places=list(s.places or module.PLACES),
                             seed=7, formulation="options")
                true = acceptable_labels(r.actions, r.not_listed, module.acceptable_at(s, ()))
                hits[name] += max(r.scores, key=r.scores.get) in true
    assert hits["tuned"] - hits["bare"] >= PER_SETTING * len(SETTINGS) // 4, hits


# --- resuming and installing safely -----------------------------------------------------

def test_a_checkpoint_resumes_through_the_weights_only_loader(trained):
    from knowno_drake.commands.finetune import check_run_contents

    run_dir, first = trained
    check_run_contents(run_dir)  # a checkpoint this trainer wrote is tensors and plain values
    again = train(CONFIG, packaged_model_path(), run_dir)
    assert again["steps_done"] == 2 and again["losses"] == first["losses"]  # resumed, not retrained


def test_a_planted_checkpoint_runs_no_code(tmp_path):
    import os

    import torch

    from knowno_drake.commands.finetune import check_run_contents

    marker = tmp_path / "ran"

    class Planted:
        def __reduce__(self):
            return os.system, (f"touch {marker}",)
    torch.save({"lora": Planted(), "optimizer": {}, "step": 0, "losses": []}, tmp_path / "checkpoint.pt")
    with pytest.raises(InputError, match="checkpoint.pt: not a checkpoint this trainer can resume from"):
        check_run_contents(tmp_path)
    with pytest.raises(Exception):
        train(CONFIG, packaged_model_path(), tmp_path)  # the trainer's own load refuses it too
    assert not marker.exists()


SHIPPED_CARD = json.loads((SHIPPED_ADAPTER.parent / "adapter.json").read_text())
SHIPPED_CARD.setdefault("steps_done", SHIPPED_CARD["steps"])  # cards before steps_done: complete runs


@pytest.mark.parametrize("changes, refusal", [
    ({}, None),  # the shipped run passes
    ({"steps_done": 0}, "it trained 0 of 1200 steps"),
    ({"loss_last_25": 0.5}, "its loss went 0.618 -> 0.500 (the gate: at most 0.5 x the first)"),
    ({"loss_first_25": 0.0, "loss_last_25": 0.0}, "its loss went 0.000 -> 0.000 (the gate: at most 0.5 x the first)"),
    ({"loss_last_25": float("nan")}, "its loss went 0.618 -> nan (the gate: at most 0.5 x the first)"),
])
def test_the_install_gate_names_the_figures(changes, refusal):
    from knowno_drake.commands.finetune import install_refusal

    assert install_refusal({**SHIPPED_CARD, **changes}) == refusal


def test_an_untrained_adapter_is_not_installed(tmp_path, capsys):
    from knowno_drake.cli import main

    shipped = {p: p.read_bytes() for p in (SHIPPED_ADAPTER, SHIPPED_ADAPTER.parent / "adapter.json")}
    code = main(["finetune", "--out", str(tmp_path / "run"), "--n-per-setting", "1",
                 "--budget-minutes", "0", "--install"])
    err = capsys.readouterr().err  # the GGUF export's progress bars, then the refusal
    ours = [line for line in err.splitlines() if line.startswith("knowno ")]
    assert code == 2 and len(ours) == 1 and "Traceback" not in err
    assert "field 'install': not installed: the adapter did not pass the gate: it trained 0 of" in ours[0]
    assert {p: p.read_bytes() for p in shipped} == shipped


def test_an_exported_adapter_loads_back_to_continue_training(trained, tmp_path):
    """``load_adapter`` is the export's inverse: the LoRA weights come back (to float16)."""
    import torch
    from peft import get_peft_model_state_dict, set_peft_model_state_dict

    model = trained[1]["model"]
    path = export_adapter(model, CONFIG.alpha, tmp_path / "adapter.gguf")
    state = {k: v.detach().clone() for k, v in get_peft_model_state_dict(model).items()}
    set_peft_model_state_dict(model, {k: torch.zeros_like(v) for k, v in state.items()})
    load_adapter(model, path)
    loaded = get_peft_model_state_dict(model)
    assert any(v.abs().max() > 0 for v in state.values())
    for key, value in state.items():
        assert torch.allclose(loaded[key], value, rtol=1e-3, atol=1e-4), key
