"""The paper's four scenario distributions (appendix A10) and scenario files.

``SETTINGS[name]`` is the setting's module (see :class:`base.Setting`): its station, its
vocabulary and its sampler; the prompt data of the same name
(:data:`planners.llm.prompts.SETTINGS`) holds its words. :func:`sample` draws ``n``
seeded tasks; :mod:`.io` reads and writes task files.
"""
from __future__ import annotations

import numpy as np

from calibration.errors import InputError
from planners.llm import prompts
from knowno_drake.scenarios import bimanual, kitchen, sorting, tabletop
from knowno_drake.scenarios.base import Task

SETTINGS = {m.NAME: m for m in (tabletop, sorting, bimanual, kitchen)}
assert tuple(SETTINGS) == prompts.SETTINGS, "every setting has a sampler and prompt data"


def get_setting(name: str):
    """The setting module called ``name``; InputError listing the known ones otherwise."""
    try:
        return SETTINGS[name]
    except KeyError:
        raise InputError(f"unknown setting {name!r} (known: {', '.join(SETTINGS)})",
                         field="setting") from None


def sample(setting: str, n: int, seed: int) -> list[Task]:
    """``n`` scenarios of ``setting`` drawn with ``numpy.random.default_rng(seed)``.

    Ids are ``"{setting}-{seed}-{i}"``, so draws with different seeds never collide.
    """
    module = get_setting(setting)
    rng = np.random.default_rng(seed)
    return [module.sample(rng, f"{setting}-{seed}-{i}") for i in range(n)]
