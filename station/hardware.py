"""The stations' Drake scenarios: ``station/scenarios/<station>.yaml`` read with
``manipulation.station.LoadScenario``, overlays on them, and objects as ``add_model``
directives. Drake's YAML and parser errors become one-line InputErrors naming the file and
the field (Drake's own messages name neither)."""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import yaml
from manipulation.station import AppendDirectives, LoadScenario, Scenario
from pydrake.common.schema import Transform
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.parsing import AddModel, ModelDirective, PackageMap

from calibration.errors import InputError
from station.objects import ObjectSpec
from station.package import PACKAGE_XML, object_url

SCENARIOS = Path(__file__).resolve().parent / "scenarios"


@dataclass(frozen=True)
class Tagged:
    """A YAML node with a type tag (``!InverseDynamicsDriver {...}``) inside a config file's
    ``drake`` overlay, kept for Drake's typed loader."""

    tag: str
    value: object


class TagLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that keeps Drake's type tags as :class:`Tagged` values."""


def _tagged(loader, suffix, node):
    if isinstance(node, yaml.MappingNode):
        return Tagged(suffix, loader.construct_mapping(node, deep=True))
    if isinstance(node, yaml.SequenceNode):
        return Tagged(suffix, loader.construct_sequence(node, deep=True))
    return Tagged(suffix, loader.construct_scalar(node))


TagLoader.add_multi_constructor("!", _tagged)


class _TagDumper(yaml.SafeDumper):
    pass


def _represent_tagged(dumper, t: Tagged):
    tag = f"!{t.tag}"
    if isinstance(t.value, dict):
        return dumper.represent_mapping(tag, t.value)
    if isinstance(t.value, list):
        return dumper.represent_sequence(tag, t.value)
    return dumper.represent_scalar(tag, str(t.value))


_TagDumper.add_representer(Tagged, _represent_tagged)


def dump(data) -> str:
    """YAML text of ``data`` (:class:`Tagged` values with their tags)."""
    return yaml.dump(data, Dumper=_TagDumper, sort_keys=False)


def station_yaml(name: str) -> Path:
    """The scenario YAML of station ``name``."""
    return SCENARIOS / f"{name}.yaml"


def _key_path(node, match, prefix=()) -> tuple[str, int] | None:
    """Dotted path and line of the first mapping key in YAML ``node`` whose (key, value)
    nodes satisfy ``match``."""
    if isinstance(node, yaml.MappingNode):
        items = [(k, v, (*prefix, k.value)) for k, v in node.value]
    elif isinstance(node, yaml.SequenceNode):
        items = [(None, v, (*prefix, str(i))) for i, v in enumerate(node.value)]
    else:
        return None
    for k, v, path in items:
        if k is not None and match(k, v):
            return ".".join(path), k.start_mark.line + 1
        found = _key_path(v, match, path)
        if found:
            return found
    return None


def field_line(text: str, field: str) -> int | None:
    """The line of dotted ``field`` (mapping keys and list indices) in YAML ``text``, or
    None when the text does not hold it."""
    node, line = yaml.compose(text, Loader=TagLoader), None
    for part in field.split("."):
        if isinstance(node, yaml.MappingNode):
            found = next(((k, v) for k, v in node.value if k.value == part), None)
            if found is None:
                return None
            line, node = found[0].start_mark.line + 1, found[1]
        elif isinstance(node, yaml.SequenceNode) and part.isdigit() and int(part) < len(node.value):
            node = node.value[int(part)]
            line = node.start_mark.line + 1
        else:
            return None
    return line


def _first_not_finite(value, where: str = "") -> str | None:
    """The dotted path of the first number in ``value`` that is NaN or infinite."""
    if isinstance(value, float) and not math.isfinite(value):
        return where
    items = value.items() if isinstance(value, dict) else enumerate(value) \
        if isinstance(value, (list, tuple)) else ()
    for k, v in items:
        found = _first_not_finite(v, f"{where}.{k}" if where else str(k))
        if found is not None:
            return found
    return None


def _located(e: Exception, text: str, path: str | None, prefix: str) -> InputError:
    """An InputError for Drake's error ``e`` on YAML ``text``: the field it is about, its
    line when ``text`` is the file's, and Drake's message on one line."""
    msg = str(e).splitlines()[0] if str(e) else type(e).__name__
    node = yaml.compose(text)
    where = None
    if "were unknown to the schema" in msg:
        names = msg.split("[", 1)[1].split("]", 1)[0].replace("'", "").split(", ")
        where = _key_path(node, lambda k, v: k.value in names)
        msg = f"unknown field {names[0]!r}"
    elif "yaml type tag value" in msg:
        tag = msg.split("'")[1]
        where = _key_path(node, lambda k, v: v.tag == f"!{tag}")
        kinds = ", ".join(sorted(set(re.findall(r"<class '[\w.]*?(\w+)'>", msg))))
        msg = f"unknown type !{tag}" + (f"; expected one of {kinds}" if kinds else "")
    field, line = where if where else (None, None)
    field = ".".join(p for p in (prefix, field) if p) or None
    return InputError(msg, path=path, line=line if prefix == "" else None, field=field)


def load_station_scenario(name_or_path: str | Path, overlay: dict | None = None, *,
                          path: str | None = None) -> Scenario:
    """The Drake scenario of a station (its name, or a scenario YAML file) with ``overlay``
    (a mapping of Scenario fields, from the file ``path``; maps merge into the station's,
    ``directives`` are appended) applied."""
    file = Path(name_or_path) if str(name_or_path).endswith(".yaml") else station_yaml(str(name_or_path))
    try:
        text = file.read_text()
    except OSError as e:
        raise InputError(f"cannot read scenario: {e.strerror}", path=str(file)) from None
    try:
        scenario = LoadScenario(filename=str(file))
    except (RuntimeError, ValueError, yaml.YAMLError) as e:
        raise _located(e, text, str(file), "") from None
    _check_models(scenario.directives, scenario, str(file), "")
    if overlay:
        bad = _first_not_finite(overlay)
        if bad is not None:
            raise InputError("must be a finite number", path=path, field=f"drake.{bad}")
        rest = {k: v for k, v in overlay.items() if k != "directives"}
        data = dump(rest) if rest else None
        extra = dump({"directives": overlay["directives"]}) if "directives" in overlay else None
        try:
            if data:
                scenario = LoadScenario(data=data, defaults=scenario)
            before = len(scenario.directives)
            if extra:
                AppendDirectives(scenario, data=extra)
        except (RuntimeError, ValueError) as e:
            raise _located(e, dump(overlay), path, "drake") from None
        _check_models(scenario.directives[before:], scenario, path, "drake")
        plant = scenario.plant_config
        if not plant.time_step > 0:  # the stations' plants are discrete
            raise InputError(f"must be a positive number of seconds, got {plant.time_step:g}",
                             path=path, field="drake.plant_config.time_step")
    return scenario


def _check_models(directives, scenario: Scenario, path, prefix: str) -> None:
    """Every added model's file exists, every driver drives an added model."""
    packages = PackageMap.MakeEmpty()  # only this project's package: Drake's remote ones download
    packages.AddPackageXml(PACKAGE_XML)
    names = {d.add_model.name for d in scenario.directives if d.add_model}
    for i, d in enumerate(directives):
        if d.add_model and not _resolves(packages, d.add_model.file):
            field = ".".join(p for p in (prefix, f"directives.{i}.add_model.file") if p)
            package = d.add_model.file.removeprefix("package://").partition("/")[0]
            if d.add_model.file.startswith("package://") and not packages.Contains(package):
                raise InputError(f"package {package!r} is not this project's (package://"
                                 f"{packages.GetPackageNames()[0]}/...); Drake would download it",
                                 path=path, field=field)
            raise InputError(f"model file {d.add_model.file!r} not found", path=path, field=field)
    for model in scenario.model_drivers:
        if not set(model.split("+")) <= names:
            field = ".".join(p for p in (prefix, f"model_drivers.{model}") if p)
            raise InputError(f"driver for unknown model {model!r}; models: {', '.join(sorted(names))}",
                             path=path, field=field)


def _resolves(packages: PackageMap, url: str) -> bool:
    if url.startswith("package://"):
        package, _, rest = url[len("package://"):].partition("/")
        return packages.Contains(package) and (Path(packages.GetPath(package)) / rest).is_file()
    return Path(url.removeprefix("file://")).is_file()


def object_directive(spec: ObjectSpec, position, yaw: float) -> ModelDirective:
    """``add_model`` of object ``spec`` (its package SDF) as a free body at ``position``."""
    pose = Transform(RigidTransform(RollPitchYaw(0, 0, yaw), list(position)))
    return ModelDirective(add_model=AddModel(name=spec.model_name, file=object_url(spec),
                                             default_free_body_pose={"body": pose}))
