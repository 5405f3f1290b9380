"""The methods, one entry each: every consumer (calibration, the rules, the CLI, the plots,
the results tables) reads them from :data:`METHODS`.

An entry is data only, so that the calibrator (calibration.conformal) and the set rules
(calibration.methods, which maps each ``rule`` to its implementation) can both read it.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Method:
    name: str
    label: str  # in tables and plots
    field: str  # the step field it reads
    rule: str  # its set rule (calibration.methods.RULES): conformal, risk, cumulative, prompt, binary, nohelp
    uses_epsilon: bool  # its set depends on epsilon (the others ignore it, as in the paper)
    help: str  # its set rule in words

    @property
    def calibrated(self) -> bool:
        """Fitted on calibration records (a calibration artifact)."""
        return self.rule in ("conformal", "risk")


METHODS: dict[str, Method] = {m.name: m for m in (
    Method("knowno", "KnowNo", "scores", "conformal", True, "CP on the MCQA scores"),
    Method("simple", "Simple Set", "scores", "cumulative", True,
           "most likely options until their mass reaches 1-epsilon"),
    Method("ensemble", "Ensemble Set", "ensemble", "cumulative", True,
           "the same on the 20-prompt argmax frequencies"),
    Method("prompt", "Prompt Set", "prompt_set", "prompt", False,
           "the options the LLM said are possibly correct"),
    Method("binary", "Binary", "binary", "binary", False,
           "no set: act on the LLM's own answer unless it said it is uncertain"),
    Method("nohelp", "No Help", "scores", "nohelp", False, "the highest-scored option, never asks"),
    Method("rawprob", "CP w/ RawProb", "rawprob", "conformal", True,
           "CP on the sentence probabilities"),
    Method("perplexity", "CP w/ Perplexity", "perplexity", "conformal", True,
           "CP on the sentence perplexities"),
    Method("risk", "Risk-controlled", "scores", "risk", True,
           "act alone on the top option when its score is at least tau, chosen so that acting "
           "alone on an unacceptable option has risk <= epsilon/2; otherwise the KnowNo set at "
           "epsilon/2"),
)}


def calibrated_methods() -> list[str]:
    """The names of the methods fitted on calibration records, in registry order."""
    return [m.name for m in METHODS.values() if m.calibrated]
