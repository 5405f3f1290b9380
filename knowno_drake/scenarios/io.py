"""Scenario files: JSONL (one scenario a line) or a YAML list, as docs/design.md specifies.

Reading validates every scenario against its setting's vocabulary and raises
:class:`InputError` naming the file, the line and the offending value.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import yaml

from calibration.atomic import atomic_write, read_text
from calibration.errors import InputError
from calibration.records import parse_json_line
from knowno_drake.scenarios import SETTINGS
from knowno_drake.scenarios.base import Task, check_entry

REQUIRED = ("id", "setting", "objects", "instruction", "acceptable", "category")
KNOWN = REQUIRED + ("places", "meta")
TEXT_MAX_CHARS = 500  # an instruction: one line of a prompt


def _items(path: Path) -> list[tuple[int, object]]:
    """(line number, parsed item) for a UTF-8 JSONL file or a YAML list."""
    text = read_text(path, "scenario file")
    if path.suffix in (".yaml", ".yml"):
        try:
            data = yaml.safe_load(text)
            lines = _item_lines(text)
        except yaml.YAMLError as e:
            mark = getattr(e, "problem_mark", None)
            raise InputError(f"not valid YAML: {getattr(e, 'problem', e)}", path=str(path),
                             line=mark.line + 1 if mark else None) from None
        except RecursionError:
            raise InputError("not valid YAML: nested too deeply", path=str(path)) from None
        if data is None:
            return []
        if not isinstance(data, list):
            raise InputError("a YAML scenario file must be a list of scenarios", path=str(path))
        return list(zip(lines, data))
    items = []
    for lineno, line in enumerate(text.split("\n"), 1):  # JSON Lines: "\n" ends a line
        if line.strip():
            items.append((lineno, parse_json_line(line, path=str(path), line=lineno)))
    return items


def _item_lines(text: str) -> list[int]:
    """The line each item of a YAML top-level list starts on, from the parser's events: an
    alias (``- *entry``) is on its own line, not on its anchor's."""
    depth, lines = 0, []
    for event in yaml.parse(text, Loader=yaml.SafeLoader):
        if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
            if depth == 1:
                lines.append(event.start_mark.line + 1)
            depth += 1
        elif isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
            depth -= 1
        elif isinstance(event, (yaml.ScalarEvent, yaml.AliasEvent)) and depth == 1:
            lines.append(event.start_mark.line + 1)
    return lines


def check_text(value, name: str, where: dict) -> str:
    """One line of prompt text: a non-empty string of at most TEXT_MAX_CHARS characters,
    without line breaks or other control characters (they would forge prompt lines)."""
    if not isinstance(value, str) or not value.strip():
        raise InputError(f"must be a non-empty string, got {value!r}", field=name, **where)
    bad = next((c for c in value if not c.isprintable()), None)
    if bad is not None:
        raise InputError(f"must be one line of text; it contains {bad!r}", field=name, **where)
    if len(value) > TEXT_MAX_CHARS:
        raise InputError(f"is {len(value)} characters long; at most {TEXT_MAX_CHARS} "
                         "(TEXT_MAX_CHARS)", field=name, **where)
    return value


def _str_list(value, name: str, where: dict) -> tuple[str, ...]:
    if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
        raise InputError(f"must be a list of names, got {value!r}", field=name, **where)
    return tuple(value)


def _known_names(values, known: tuple[str, ...], kind: str, module, where: dict,
                 name: str) -> tuple[str, ...]:
    """``values`` as a tuple of names from ``known``, each once."""
    values = _str_list(list(values) if isinstance(values, tuple) else values, name, where)
    for v in values:
        if v not in known:
            listed = ", ".join(known) or "none: its targets are the objects"
            raise InputError(f"unknown {kind} {v!r} for setting {module.NAME!r} "
                             f"(known: {listed})", field=name, **where)
    twice = sorted({v for v in values if values.count(v) > 1})
    if twice:
        raise InputError(f"{kind} {twice[0]!r} is listed twice", field=name, **where)
    return values


def check_objects(module, objects, where: dict, name: str = "objects") -> tuple[str, ...]:
    """``objects`` as a tuple: names the setting knows, each once, at least one."""
    objects = _known_names(objects, module.OBJECTS, "object", module, where, name)
    if not objects:
        raise InputError("must name at least one object", field=name, **where)
    return objects


def check_places(module, places, where: dict, name: str = "places") -> tuple[str, ...]:
    """``places`` as a tuple: places the setting knows, each once."""
    return _known_names(places, module.PLACES, "place", module, where, name)


def check_positions(positions, objects: tuple[str, ...], where: dict) -> None:
    """``meta.positions``: objects of the scenario -> [x, y], two finite numbers (m)."""
    if not isinstance(positions, dict):
        raise InputError(f"must be a mapping of object -> [x, y], got {positions!r}"[:200],
                         field="meta.positions", **where)
    for name, xy in positions.items():
        field = f"meta.positions.{name}"
        if name not in objects:
            raise InputError(f"{name!r} is not one of the scenario's objects", field=field, **where)
        if not (isinstance(xy, (list, tuple)) and len(xy) == 2 and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                for v in xy)):
            raise InputError(f"must be [x, y], two finite numbers (m), got {xy!r}"[:200],
                             field=field, **where)


def parse_task(item, *, setting: str | None = None, path: str | None = None,
                   line: int | None = None) -> Task:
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
    check_text(item["instruction"], "instruction", where)
    if setting is not None and item["setting"] != setting:
        raise InputError(f"setting {item['setting']!r} but {setting!r} was asked for",
                         field="setting", **where)
    if item["setting"] not in SETTINGS:
        raise InputError(f"unknown setting {item['setting']!r} (known: {', '.join(SETTINGS)})",
                         field="setting", **where)
    module = SETTINGS[item["setting"]]
    objects = check_objects(module, item["objects"], where)
    places = None if item.get("places") is None else check_places(module, item["places"], where)
    if item.get("category") not in module.CATEGORIES:
        raise InputError(f"unknown category {item['category']!r} "
                         f"(known: {', '.join(module.CATEGORIES)})", field="category", **where)
    meta = item.get("meta") or {}
    if not isinstance(meta, dict):
        raise InputError("must be a mapping", field="meta", **where)
    if meta.get("positions") is not None:
        check_positions(meta["positions"], objects, where)
    for entry in _entries(item["acceptable"], module, where):
        check_entry(entry, vocabulary=module.OBJECTS, places=places or module.PLACES,
                    objects=objects, where=where)
    return Task(id=item["id"], setting=item["setting"], objects=objects,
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


def read_tasks(path, setting: str | None = None) -> list[Task]:
    """Every scenario in ``path`` (``.jsonl``, ``.yaml``/``.yml``); ids must be unique, and
    a file without any scenario is an error."""
    path = Path(path)
    scenarios, seen = [], {}
    for line, item in _items(path):
        s = parse_task(item, setting=setting, path=str(path), line=line)
        if s.id in seen:
            raise InputError(f"duplicate id {s.id!r} (first on line {seen[s.id]})",
                             path=str(path), line=line, field="id")
        seen[s.id] = line
        scenarios.append(s)
    if not scenarios:
        raise InputError("no scenarios: the file is empty", path=str(path))
    return scenarios


def write_tasks(path, scenarios: list[Task]) -> None:
    """Write ``scenarios`` atomically, as YAML for ``.yaml``/``.yml`` and JSONL otherwise."""
    path = Path(path)
    with atomic_write(path) as f:
        if path.suffix in (".yaml", ".yml"):
            yaml.safe_dump([s.to_dict() for s in scenarios], f, sort_keys=False,
                           allow_unicode=True)
        else:
            for s in scenarios:
                f.write(json.dumps(s.to_dict()) + "\n")
