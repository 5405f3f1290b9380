"""Scenario files: JSONL (one scenario a line) or a YAML list, as docs/design.md specifies.

Reading validates every scenario against its setting's vocabulary and raises
:class:`InputError` naming the file, the line and the offending value.
"""
from __future__ import annotations

import json
from pathlib import Path

import yaml

from calibration.atomic import atomic_write
from calibration.errors import InputError
from knowno_drake.scenarios import SETTINGS
from knowno_drake.scenarios.base import Scenario, check_entry

REQUIRED = ("id", "setting", "objects", "instruction", "acceptable", "category")
KNOWN = REQUIRED + ("places", "meta")


def _items(path: Path) -> list[tuple[int, object]]:
    """(line number, parsed item) for a JSONL file or a YAML list."""
    try:
        text = path.read_text()
    except OSError as e:
        raise InputError(f"cannot read scenario file: {e.strerror}", path=str(path)) from None
    if path.suffix in (".yaml", ".yml"):
        try:
            nodes = yaml.compose(text, Loader=yaml.SafeLoader)
            data = yaml.safe_load(text)
        except yaml.YAMLError as e:
            mark = getattr(e, "problem_mark", None)
            raise InputError(f"not valid YAML: {getattr(e, 'problem', e)}", path=str(path),
                             line=mark.line + 1 if mark else None) from None
        if data is None:
            return []
        if not isinstance(data, list):
            raise InputError("a YAML scenario file must be a list of scenarios", path=str(path))
        return [(n.start_mark.line + 1, item) for n, item in zip(nodes.value, data)]
    items = []
    for lineno, line in enumerate(text.splitlines(), 1):
        if line.strip():
            try:
                items.append((lineno, json.loads(line)))
            except json.JSONDecodeError as e:
                raise InputError(f"not valid JSON: {e.msg}", path=str(path), line=lineno) from None
    return items


def _str_list(value, name: str, where: dict) -> tuple[str, ...]:
    if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
        raise InputError(f"must be a list of names, got {value!r}", field=name, **where)
    return tuple(value)


def parse_scenario(item, *, setting: str | None = None, path: str | None = None,
                   line: int | None = None) -> Scenario:
    """Validate one parsed item; ``setting`` (if given) is the setting it must belong to."""
    where = {"path": path, "line": line}
    if not isinstance(item, dict):
        raise InputError(f"a scenario must be a mapping, got {type(item).__name__}", **where)
    for key in REQUIRED:
        if key not in item:
            raise InputError("missing", field=key, **where)
    extra = sorted(set(item) - set(KNOWN))
    if extra:
        raise InputError(f"unknown key(s) {', '.join(extra)}", field=extra[0], **where)
    for key in ("id", "setting", "instruction", "category"):
        if not isinstance(item[key], str) or not item[key]:
            raise InputError(f"must be a non-empty string, got {item[key]!r}", field=key, **where)
    if setting is not None and item["setting"] != setting:
        raise InputError(f"setting {item['setting']!r} but {setting!r} was asked for",
                         field="setting", **where)
    if item["setting"] not in SETTINGS:
        raise InputError(f"unknown setting {item['setting']!r} (known: {', '.join(SETTINGS)})",
                         field="setting", **where)
    module = SETTINGS[item["setting"]]
    objects = _str_list(item["objects"], "objects", where)
    for o in objects:
        if o not in module.OBJECTS:
            raise InputError(f"unknown object {o!r} for setting {module.NAME!r} "
                             f"(known: {', '.join(module.OBJECTS)})", field="objects", **where)
    places = None if item.get("places") is None else _str_list(item["places"], "places", where)
    for p in places or ():
        if p not in module.PLACES:
            raise InputError(f"unknown place {p!r} for setting {module.NAME!r} "
                             f"(known: {', '.join(module.PLACES)})", field="places", **where)
    if item.get("category") not in module.CATEGORIES:
        raise InputError(f"unknown category {item['category']!r} "
                         f"(known: {', '.join(module.CATEGORIES)})", field="category", **where)
    meta = item.get("meta") or {}
    if not isinstance(meta, dict):
        raise InputError("must be a mapping", field="meta", **where)
    for entry in _entries(item["acceptable"], module, where):
        check_entry(entry, vocabulary=module.OBJECTS, places=places or module.PLACES,
                    objects=objects, where=where)
    return Scenario(id=item["id"], setting=item["setting"], objects=objects,
                    instruction=item["instruction"], acceptable=item["acceptable"],
                    category=item["category"], places=places, meta=meta)


def _entries(acceptable, module, where: dict) -> list:
    """All entries of ``acceptable`` (flat list, list per step, or the setting's rule)."""
    if isinstance(acceptable, str):
        if acceptable != getattr(module, "RULE", None):
            hint = f"the rule {module.RULE!r}" if hasattr(module, "RULE") else "no rule"
            raise InputError(f"unknown rule {acceptable!r}; setting {module.NAME!r} has {hint}",
                             field="acceptable", **where)
        return []
    if not isinstance(acceptable, list) or not acceptable:
        raise InputError("must be a non-empty list of entries", field="acceptable", **where)
    if module.STEPS == 1:
        return acceptable
    if not all(isinstance(step, list) and step for step in acceptable):
        raise InputError(f"setting {module.NAME!r} is multi-step: give one non-empty list of "
                         "entries per step, or its rule", field="acceptable", **where)
    return [e for step in acceptable for e in step]


def read_scenarios(path, setting: str | None = None) -> list[Scenario]:
    """Every scenario in ``path`` (``.jsonl``, ``.yaml``/``.yml``); ids must be unique."""
    path = Path(path)
    scenarios, seen = [], {}
    for line, item in _items(path):
        s = parse_scenario(item, setting=setting, path=str(path), line=line)
        if s.id in seen:
            raise InputError(f"duplicate id {s.id!r} (first on line {seen[s.id]})",
                             path=str(path), line=line, field="id")
        seen[s.id] = line
        scenarios.append(s)
    return scenarios


def write_scenarios(path, scenarios: list[Scenario]) -> None:
    """Write ``scenarios`` atomically, as YAML for ``.yaml``/``.yml`` and JSONL otherwise."""
    path = Path(path)
    with atomic_write(path) as f:
        if path.suffix in (".yaml", ".yml"):
            yaml.safe_dump([s.to_dict() for s in scenarios], f, sort_keys=False,
                           allow_unicode=True)
        else:
            for s in scenarios:
                f.write(json.dumps(s.to_dict()) + "\n")
