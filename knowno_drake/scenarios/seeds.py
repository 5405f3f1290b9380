"""Which sampler seeds serve which purpose, written down once and kept disjoint.

Calibration and test records, the demo's episodes, the fine-tuning validation draws and
the fine-tuning training draws never share a seed, so no scenario the adapter was trained
on is ever calibrated or tested on. ``check_seed`` enforces it where seeds come in.
"""
from __future__ import annotations

import zlib

from calibration.errors import InputError

SEEDS = {
    "calibration": range(0, 1),   # data/records/S-cal.jsonl
    "test": range(1, 2),          # data/records/S-test.jsonl
    "validation": range(2, 3),    # fine-tuning's before/after accuracy (benchmarks/finetune.py)
    "dense": range(3, 5),         # benchmarks/dense_tables.py: tasks on crowded tables (3 was
                                  # debugged on; 4 is the fresh check)
    "demo": range(7, 8),          # knowno demo's episodes
    "train": range(1000, 2000),   # knowno finetune
}
_ALL = [s for r in SEEDS.values() for s in r]
assert len(_ALL) == len(set(_ALL)), "seed ranges overlap"


def check_seed(seed: int, *, training: bool) -> None:
    """InputError when a training run gets a non-training seed, or any other use a training one."""
    if (seed in SEEDS["train"]) != training:
        train = SEEDS["train"]
        raise InputError(f"sampler seed {seed} is {'not ' if training else ''}a training seed "
                         f"({train.start}-{train.stop - 1} are reserved for knowno finetune)",
                         field="seed")


def scenario_seed(seed: int, scenario_id: str) -> int:
    """A per-scenario seed that does not depend on the order scenarios run in."""
    return (seed * 1_000_003 + zlib.crc32(scenario_id.encode())) % 2**31
