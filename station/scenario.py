"""Station configs (YAML): which station, which objects where, and overlays on its Drake
scenario; and their object placements.

A :class:`StationConfig` names the station, the objects (explicit positions, or placed at
random with a seed inside the station's object area, no overlaps), the cameras kept, what
the planner observes, the suction cup, and a ``drake`` overlay on the station's scenario
YAML (:mod:`station.hardware`). :func:`drake_scenario` turns it into the
``manipulation.station.Scenario`` that ``MakeHardwareStation`` builds. Bad input raises
:class:`calibration.errors.InputError` naming the file and field.
"""
from __future__ import annotations

import functools
import math
import random
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import yaml
from pydantic import (BaseModel, ConfigDict, Field, PrivateAttr, ValidationError, field_validator,
                      model_validator)

from calibration.errors import InputError, describe_validation
from station import hardware, layout
from station.objects import ObjectSpec, get_object

Vec3 = tuple[float, float, float]


class _Config(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)  # every number finite


class ObjectConfig(_Config):
    """One object: ``position`` [x, y] on the work surface (or [x, y, z]); None = random."""

    name: str
    position: tuple[float, float] | tuple[float, float, float] | None = None
    yaw: float = 0.0
    mass: float | None = Field(None, gt=0, description="override the table's mass (kg)")

    @field_validator("name")
    @classmethod
    def _known(cls, v: str) -> str:
        get_object(v)
        return v


class RandomPlacement(_Config):
    """Where objects without a position go: uniform in ``area`` (default: the station's)."""

    seed: int = 0
    area: tuple[tuple[float, float], tuple[float, float]] | None = None
    min_gap: float = Field(0.02, ge=0)
    random_yaw: bool = True


class SuctionConfig(_Config):
    rated_force: float = Field(15.0, gt=0, description="N the cup holds before it slips")
    seal_distance: float = Field(0.005, gt=0, le=0.05, description="m, cup to surface")
    leak_distance: float = Field(0.01, gt=0, le=0.1, description="m of slip that breaks the seal")


class SimulatorConfig(_Config):
    target_realtime_rate: float = Field(0.0, ge=0)


class StationConfig(_Config):
    """What one run of a station holds: which station, its objects and how they are
    placed, the cameras kept, what the planner observes, the suction cup, and ``drake``, a
    Drake scenario overlay (``manipulation.station.Scenario`` fields) on the station's YAML."""

    station: Literal["bimanual", "tabletop", "kitchen"]
    objects: list[ObjectConfig] = Field(default_factory=list)
    random_placement: RandomPlacement = Field(default_factory=RandomPlacement)
    cameras: list[str] | None = Field(None, description="names of the station's cameras to "
                                      "keep; None keeps them all, [] none")
    observation: Literal["oracle", "perception"] = "oracle"
    suction: SuctionConfig = Field(default_factory=SuctionConfig)
    simulator: SimulatorConfig = Field(default_factory=SimulatorConfig)
    drake: dict | None = Field(None, description="overlay on the station's scenario YAML "
                               "(plant_config, cameras, model_drivers, visualization, ...); "
                               "its directives are appended")

    @model_validator(mode="after")
    def _consistent(self):
        if self.observation == "perception" and self.cameras == []:
            raise ValueError("observation 'perception' needs at least one camera")
        if self.cameras and len(set(self.cameras)) < len(self.cameras):
            raise ValueError(f"camera names must be unique, got {self.cameras}")
        return self

    _path: str | None = PrivateAttr(None)  # the file it came from, for errors at build

    @property
    def layout(self) -> layout.Layout:
        return layout.station(self.station)


@dataclass(frozen=True)
class Placement:
    """Where one object starts: body-origin position, yaw about z, and its mass."""

    spec: ObjectSpec
    position: Vec3
    yaw: float
    mass: float


def parse_station_config(data: object, *, path: str | None = None) -> StationConfig:
    """Validate a mapping into a :class:`StationConfig` (InputError naming the bad field)."""
    if not isinstance(data, dict):
        raise InputError("a scenario must be a mapping with at least 'station'", path=path)
    try:
        config = StationConfig.model_validate(data)
    except ValidationError as e:
        field, msg = describe_validation(e)
        raise InputError(msg, path=path, field=field) from None
    config._path = path
    placements(config, path=path)  # overlaps / unplaceable objects are config errors too
    if config.drake is not None or config.cameras:
        drake_scenario(config)  # the overlay's fields, tags, model files, drivers; cameras
    return config


def _read_yaml(path: str):
    try:
        text = Path(path).read_text()
    except OSError as e:
        raise InputError(f"cannot read scenario: {e.strerror}", path=path) from None
    try:
        return yaml.load(text, Loader=hardware.TagLoader)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        raise InputError(f"not valid YAML: {getattr(e, 'problem', e)}", path=path,
                         line=mark.line + 1 if mark else None) from None


def _overlay(base: dict, top: dict) -> dict:
    """``top`` merged into ``base``: mappings recursively, ``objects`` by name (an object
    of ``top`` updates the same-named one of ``base`` or is added), anything else replaced."""
    out = dict(base)
    for key, value in top.items():
        if key == "objects" and isinstance(value, list) and isinstance(base.get(key), list):
            objs = {o.get("name"): dict(o) for o in base[key] if isinstance(o, dict)}
            for o in value:
                name = o.get("name") if isinstance(o, dict) else None
                objs[name] = {**objs.get(name, {}), **o} if name in objs else o
            out[key] = list(objs.values())
        elif isinstance(value, dict) and isinstance(base.get(key), dict):
            out[key] = _overlay(base[key], value)
        else:
            out[key] = value
    return out


def load_station_config(path: str | Path, *overlays: str | Path) -> StationConfig:
    """Read and validate a station config YAML file, with ``overlays`` (files of the same
    format) merged on top in order; errors name the last file read."""
    files = [str(p) for p in (path, *overlays)]
    data = _read_yaml(files[0])
    for f in files[1:]:
        top = _read_yaml(f)
        if not isinstance(top, dict):
            raise InputError("an overlay must be a mapping", path=f)
        data = _overlay(data, top) if isinstance(data, dict) else data
    try:
        return parse_station_config(data, path=files[-1])
    except InputError as e:
        if e.line is not None or e.field is None or e.path != files[-1]:
            raise
        line = hardware.field_line(Path(files[-1]).read_text(), e.field)
        raise InputError(e.message, path=e.path, line=line, field=e.field) from None


def drake_scenario(config: StationConfig):
    """The ``manipulation.station.Scenario`` of ``config``: the station's YAML, the
    ``drake`` overlay, only the kept cameras, and an ``add_model`` directive per object
    (objects with a mass override are added from generated SDF by the builder instead)."""
    scenario = hardware.load_station_scenario(config.station, config.drake, path=config._path)
    if config.cameras is not None:
        known = {c.name for c in scenario.cameras.values()}
        for i, name in enumerate(config.cameras):
            if name not in known:
                raise InputError(f"unknown camera {name!r}; station cameras: "
                                 f"{', '.join(sorted(known))}", path=config._path,
                                 field=f"cameras.{i}")
        scenario.cameras = {k: c for k, c in scenario.cameras.items() if c.name in config.cameras}
    for p in placements(config):
        if p.mass == p.spec.mass:
            scenario.directives.append(hardware.object_directive(p.spec, p.position, p.yaw))
    return scenario


_DEFAULT_OBJECTS = {
    "bimanual": ["Coke can", "mango", "red block", "banana"],
    "tabletop": ["blue block", "red block", "yellow block", "green bowl", "blue bowl"],
    "kitchen": ["Coke", "apple", "clean sponge"],
}


def default_station_config(station: str) -> StationConfig:
    """The default scenario of ``station``: a few of its objects at seeded random places."""
    if station not in _DEFAULT_OBJECTS:
        raise InputError(f"unknown station {station!r}; expected one of "
                         f"{sorted(_DEFAULT_OBJECTS)}", field="station")
    return parse_station_config({"station": station,
                           "objects": [{"name": n} for n in _DEFAULT_OBJECTS[station]]})


def placements(scenario: StationConfig, *, path: str | None = None) -> list[Placement]:
    """Start poses of every object: explicit ones as given, the rest drawn with the seed.

    Random centres lie in the area (the arm's reach); footprints plus ``min_gap`` overlap
    neither each other nor a fixture standing on the surface (a plate: a bowl placed over its
    rim starts pushed off it); the random ones are redrawn together up to ``_RESTARTS`` times. Objects rest
    on the work surface (z = 0) unless a z is given. Raises InputError on an explicit
    overlap, a duplicate name, or when the random ones do not fit in the area. Computed
    once per distinct station, objects and placement (a build asks several times).
    """
    key = scenario.model_dump_json(include={"station", "objects", "random_placement"})
    return list(_placements(key, path))


@functools.lru_cache(maxsize=64)
def _placements(key: str, path: str | None) -> tuple[Placement, ...]:
    scenario = StationConfig.model_validate_json(key)
    rp = scenario.random_placement
    area = rp.area or (scenario.layout.object_area.x, scenario.layout.object_area.y)
    rng = random.Random(rp.seed)
    names = [o.name for o in scenario.objects]
    fixed: list[Placement] = []
    for i, obj in enumerate(scenario.objects):
        spec, field = get_object(obj.name), f"objects.{i}"
        if obj.name in names[:i]:
            raise InputError(f"object {obj.name!r} appears twice", path=path, field=f"{field}.name")
        if obj.position is not None:
            if _overlaps(spec, obj.position[:2], fixed, rp.min_gap):
                raise InputError(f"{obj.name!r} overlaps another object", path=path,
                                 field=f"{field}.position")
            if len(obj.position) == 2 and _on_fixture(spec, obj.position, scenario.layout, 0.0):
                raise InputError(f"{obj.name!r} overlaps a fixture of the {scenario.station} station",
                                 path=path, field=f"{field}.position")
            z = obj.position[2] if len(obj.position) == 3 else spec.rest_z
            fixed.append(Placement(spec, (*obj.position[:2], z), obj.yaw, obj.mass or spec.mass))
    free = [o for o in scenario.objects if o.position is None]
    for _ in range(_RESTARTS):
        done = _draw(free, fixed, area, rp, rng, scenario.layout)
        if done is not None:
            return tuple(sorted(done, key=lambda p: names.index(p.spec.name)))
    raise InputError(f"cannot place {', '.join(o.name for o in free)} at random without "
                     f"overlaps in area {area}", path=path, field="random_placement.area")


_RESTARTS = 50


def _overlaps(spec: ObjectSpec, xy, done: list[Placement], gap: float) -> bool:
    return any(math.dist(xy, q.position[:2]) < spec.footprint_radius + q.spec.footprint_radius
               + gap for q in done)


def _on_fixture(spec: ObjectSpec, xy, surface: layout.Layout, gap: float) -> bool:
    """Whether ``spec``'s footprint at ``xy`` on the work surface comes within ``gap`` of a
    fixture standing on it (a plate, the cooktop): it would start pushed by it."""
    return surface.surface_clearance(xy, spec.footprint_radius, spec.height) < gap


def _draw(free, fixed, area, rp: RandomPlacement, rng, surface: layout.Layout) -> list[Placement] | None:
    """One attempt at placing ``free`` objects around ``fixed`` ones and off the fixtures of
    ``surface`` (None: no room)."""
    done = list(fixed)
    for obj in free:
        spec = get_object(obj.name)
        for _ in range(200):  # centres (where the tool goes) inside the area
            xy = (rng.uniform(*area[0]), rng.uniform(*area[1]))
            if not _overlaps(spec, xy, done, rp.min_gap) and not _on_fixture(spec, xy, surface, rp.min_gap):
                break
        else:
            return None
        yaw = rng.uniform(-math.pi, math.pi) if rp.random_yaw else obj.yaw
        done.append(Placement(spec, (xy[0], xy[1], spec.rest_z), yaw, obj.mass or spec.mass))
    return done
