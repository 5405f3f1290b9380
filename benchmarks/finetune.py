"""What fine-tuning cost and what it bought, for the shipped adapter.

Cost comes from the adapter's card (``planners/llm/adapter/adapter.json``, written by the
``knowno finetune`` run that made it): training time per example and in all; the example
count is recomputed from the card's config. Accuracy is top-1 on the same fresh
validation scenarios for both contenders (``docs/results/accuracy.py``, resumable: rows
already measured with the same provenance are reused): before = the bare model's MCQA
letters (the old default), after = the shipped planner's per-option scores, and after on
the scenarios whose instruction phrasing or template is held out from training.

Prints ``finetune: examples=... s_per_example=... wall_s=... top1_before=... top1_after=...
top1_heldout_templates=...``.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "docs" / "results"))

import accuracy  # noqa: E402
from knowno_drake.finetune.examples import make_decisions  # noqa: E402
from planners.llm.backends import SHIPPED_ADAPTER  # noqa: E402


def examples_trained(card: dict) -> int:
    """Candidate prompts the run trained on (its config's decisions, steps done)."""
    cfg = card["config"]
    decisions = make_decisions(list(cfg["settings"]), cfg["n_per_setting"], cfg["seed"])
    per_epoch = sum(len(d.queries) for d in decisions)
    done = card.get("steps_done", card["steps"]) / card["steps"]
    return round(per_epoch * cfg["epochs"] * done)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=30, help="validation scenarios per setting")
    args = ap.parse_args()
    card = json.loads((SHIPPED_ADAPTER.parent / "adapter.json").read_text())
    journal = accuracy.HERE / "accuracy.jsonl"
    for contender in ("base-letters", "tuned-options"):
        accuracy.measure(contender, args.n, journal)
    measured = accuracy.rows(journal)

    def top1(contender: str, heldout_only: bool = False) -> float:
        hits = [r["top1"] for r in measured if r["contender"] == contender
                and (r["heldout"] or not heldout_only)]
        return sum(hits) / len(hits)
    print(f"finetune: examples={examples_trained(card)} s_per_example={card['s_per_example']} "
          f"wall_s={card['wall_s']:.0f} top1_before={top1('base-letters'):.3f} "
          f"top1_after={top1('tuned-options'):.3f} "
          f"top1_heldout_templates={top1('tuned-options', heldout_only=True):.3f}")


if __name__ == "__main__":
    main()
