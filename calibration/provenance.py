"""Provenance: what produced a record's scores, and the one check that two provenances agree.

A record carries it at ``meta["provenance"]``; a calibration artifact carries the
provenance of the records it was fitted on. Records without one (e.g. synthetic ones) have
provenance None. Mixing provenances is an error: :func:`check_same` is the one check, and
its message names the first differing key and both values.
"""
from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING

from pydantic import ConfigDict, TypeAdapter, ValidationError, with_config
from typing_extensions import TypedDict

from calibration.errors import InputError, describe_validation

if TYPE_CHECKING:
    from calibration.records import Record


@with_config(ConfigDict(extra="forbid", strict=True))
class CodeVersion(TypedDict):
    """The code that collected the record (``knowno_drake.provenance.code_version``)."""

    version: str | None
    commit: str | None
    dirty: bool | None


@with_config(ConfigDict(extra="forbid", strict=True))
class Provenance(TypedDict):
    """The model and adapter (sha256, or ``"openai:<name>"``), the prompt templates' sha256,
    how options were made and scored, and the code version."""

    model: str
    adapter: str | None
    prompt_template: str
    options_mode: str
    formulation: str
    code: CodeVersion


# The keys that say which planner scored (all but the code version): records of one planner
# at other commits may calibrate it.
SCORER = ("model", "adapter", "prompt_template", "options_mode", "formulation")
_ADAPTER = TypeAdapter(Provenance)
_HASH = re.compile(r"[0-9a-f]{40,64}")


def validate_provenance(value) -> Provenance:
    """``value`` as a Provenance; ValueError naming the first bad key."""
    try:
        return _ADAPTER.validate_python(value)
    except ValidationError as e:
        field, msg = describe_validation(e)
        key = ".".join(p for p in ("provenance", field) if p)
        raise ValueError(f"'{key}': {msg}") from None


def _flat(provenance: dict, prefix: str = "") -> dict:
    """``{"model": ..., "code.commit": ...}``: nested keys dotted."""
    out = {}
    for key, value in provenance.items():
        if isinstance(value, dict):
            out.update(_flat(value, f"{prefix}{key}."))
        else:
            out[prefix + key] = value
    return out


def _show(value) -> str:
    return value[:12] if isinstance(value, str) and _HASH.fullmatch(value) else str(value)


def describe(provenance: dict | None) -> str:
    """One line, hashes shortened: ``model=3f2a91c0d4e1 adapter=None ... code.dirty=False``."""
    if provenance is None:
        return "None"
    return " ".join(f"{k}={_show(v)}" for k, v in _flat(provenance).items())


def check_same(expected: dict | None, got: dict | None, *, expected_from: str, got_from: str,
               keys: Iterable[str] | None = None, path: str | None = None,
               line: int | None = None, field: str | None = None) -> None:
    """InputError unless the provenances agree on ``keys`` (top-level keys; default all).

    The message names the first differing key and both values with where each came from;
    ``path``, ``line`` and ``field`` (where ``got`` sits in its file) locate the error.
    """
    if expected is None or got is None:
        if expected is got:
            return
        key, a, b = "", f"it is {describe(expected)}", describe(got)
    else:
        a_flat, b_flat = _flat(expected), _flat(got)
        wanted = None if keys is None else set(keys)
        diff = [k for k in {**a_flat, **b_flat}
                if (wanted is None or k.split(".")[0] in wanted) and a_flat.get(k) != b_flat.get(k)]
        if not diff:
            return
        key = diff[0]
        a, b = f"{key} is {_show(a_flat.get(key))}", _show(b_flat.get(key))
    raise InputError(f"provenance differs: {a} in {expected_from} but {b} in {got_from}",
                     path=path, line=line,
                     field=None if field is None else ".".join(p for p in (field, key) if p))


def _where(record: Record) -> str:
    return f"record {record.id!r}" + ("" if record.line is None else f" (line {record.line})")


def common_provenance(records: Sequence[Record], path: str | None = None,
                      field: str = "scores") -> dict | None:
    """The provenance of step field ``field`` (Record.field_provenance) every record shares
    (None when none has one); an InputError naming the first record that differs (its line
    in ``path``), the key and both values."""
    if not records:
        return None
    first = records[0]
    where = "meta.provenance" if field == "scores" else f"meta.baselines.{field}"
    for rec in records[1:]:
        check_same(first.field_provenance(field), rec.field_provenance(field),
                   expected_from=_where(first), got_from=_where(rec), path=path,
                   line=rec.line if path else None, field=where)
    return first.field_provenance(field)
