"""Typed scenario configs (YAML) for the three stations, and their object placements.

A scenario names the station, the objects (explicit positions, or placed at random with a
seed inside the station's object area, no overlaps), the cameras, the plant, the suction
and the simulator. Bad input raises :class:`calibration.errors.InputError` naming the field.
"""
from __future__ import annotations

import math
import random
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from calibration.errors import InputError
from station import layout
from station.objects import ObjectSpec, get_object

Vec3 = tuple[float, float, float]


class _Config(BaseModel):
    model_config = ConfigDict(extra="forbid")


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


class CameraConfig(_Config):
    """An RGB-D camera at ``position`` looking at ``target`` (world frame, m)."""

    name: str = "camera0"
    position: Vec3 | None = None
    target: Vec3 | None = None
    width: int = Field(640, ge=16, le=4096)
    height: int = Field(480, ge=16, le=4096)
    fov_y_deg: float = Field(55.0, gt=1, lt=170)
    fps: float | None = Field(None, gt=0, description="image updates per simulated second; "
                              "None renders when an image is read (always current)")

    @model_validator(mode="after")
    def _looks_somewhere(self):
        if self.position is not None and self.target is not None and \
                math.dist(self.position, self.target) < 1e-3:
            raise ValueError("camera position and target coincide")
        return self


class PlantConfig(_Config):
    time_step: float = Field(0.004, gt=0, le=0.02)
    contact_model: Literal["point", "hydroelastic_with_fallback"] = "point"
    discrete_contact_approximation: Literal["sap", "tamsi", "lagged", "similar"] = "sap"


class ControllerConfig(_Config):
    """Per-joint inverse-dynamics PID gains (shared by every arm)."""

    kp: float = Field(200.0, gt=0)
    kd: float = Field(30.0, ge=0)
    ki: float = Field(5.0, ge=0)


class SuctionConfig(_Config):
    rated_force: float = Field(15.0, gt=0, description="N the cup holds before it slips")
    seal_distance: float = Field(0.005, gt=0, le=0.05, description="m, cup to surface")
    leak_distance: float = Field(0.01, gt=0, le=0.1, description="m of slip that breaks the seal")


class SimulatorConfig(_Config):
    target_realtime_rate: float = Field(0.0, ge=0)


class VisualizationConfig(_Config):
    publish_period: float = Field(1 / 30, gt=0)


# Default cameras (position, target in m), placed where neither the arms nor the fixtures
# hide objects: the tabletop UR5 stands at x = 0, so its camera looks from beyond the table;
# the kitchen's microwave is beyond the counter (+x) and its bins below it (-y); the iiwa
# arms reach out over the table at y = +-0.4, so two cameras look under them from the far
# corners (perception keeps each object's largest view).
_DEFAULT_CAMERAS = {
    "tabletop": [((0.91, 0.0, 0.9), (0.46, 0.0, 0.0))],
    "kitchen": [((0.385, -0.525, 0.9), (0.335, -0.075, 0.0))],
    "bimanual": [((1.0, 0.9, 1.0), (0.46, 0.2, 0.0)), ((1.0, -0.9, 1.0), (0.46, -0.2, 0.0))],
}


class Scenario(_Config):
    """A whole station scenario; ``cameras`` None means one default camera per work area."""

    station: Literal["bimanual", "tabletop", "kitchen"]
    objects: list[ObjectConfig] = Field(default_factory=list)
    random_placement: RandomPlacement = Field(default_factory=RandomPlacement)
    cameras: list[CameraConfig] | None = None
    observation: Literal["oracle", "perception"] = "oracle"
    plant: PlantConfig = Field(default_factory=PlantConfig)
    controller: ControllerConfig = Field(default_factory=ControllerConfig)
    suction: SuctionConfig = Field(default_factory=SuctionConfig)
    simulator: SimulatorConfig = Field(default_factory=SimulatorConfig)
    visualization: VisualizationConfig = Field(default_factory=VisualizationConfig)

    @model_validator(mode="after")
    def _consistent(self):
        if self.observation == "perception" and self.cameras == []:
            raise ValueError("observation 'perception' needs at least one camera")
        names = [c.name for c in self.cameras or []]
        if len(set(names)) < len(names):
            raise ValueError(f"camera names must be unique, got {names}")
        return self

    @property
    def layout(self) -> layout.Station:
        return layout.station(self.station)

    def camera_configs(self) -> list[CameraConfig]:
        """The cameras: the station's defaults (``cameras`` None), or the given ones with a
        missing position or target taken from the station's first default camera."""
        defaults = _DEFAULT_CAMERAS[self.station]
        if self.cameras is None:
            return [CameraConfig(name=f"camera{k}", position=p, target=t)
                    for k, (p, t) in enumerate(defaults)]
        p0, t0 = defaults[0]
        return [c.model_copy(update={"position": c.position or p0, "target": c.target or t0})
                for c in self.cameras]


@dataclass(frozen=True)
class Placement:
    """Where one object starts: body-origin position, yaw about z, and its mass."""

    spec: ObjectSpec
    position: Vec3
    yaw: float
    mass: float


def _from_validation_error(e: ValidationError, path: str | None) -> InputError:
    err = e.errors()[0]
    where = ".".join(str(p) for p in err["loc"])
    msg = err["msg"]
    if isinstance(err.get("ctx", {}).get("error"), InputError):
        msg = str(err["ctx"]["error"])
    return InputError(msg, path=path, field=where or None)


def parse_scenario(data: object, *, path: str | None = None) -> Scenario:
    """Validate a mapping into a :class:`Scenario` (InputError naming the bad field)."""
    if not isinstance(data, dict):
        raise InputError("a scenario must be a mapping with at least 'station'", path=path)
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as e:
        raise _from_validation_error(e, path) from None
    placements(scenario, path=path)  # overlaps / unplaceable objects are config errors too
    return scenario


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario YAML file."""
    p = str(path)
    try:
        text = Path(p).read_text()
    except OSError as e:
        raise InputError(f"cannot read scenario: {e.strerror}", path=p) from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        raise InputError(f"not valid YAML: {getattr(e, 'problem', e)}", path=p,
                         line=mark.line + 1 if mark else None) from None
    return parse_scenario(data, path=p)


_DEFAULT_OBJECTS = {
    "bimanual": ["Coke can", "mango", "red block", "banana"],
    "tabletop": ["blue block", "red block", "yellow block", "green bowl", "blue bowl"],
    "kitchen": ["Coke", "apple", "clean sponge"],
}


def default_scenario(station: str) -> Scenario:
    """The default scenario of ``station``: a few of its objects at seeded random places."""
    if station not in _DEFAULT_OBJECTS:
        raise InputError(f"unknown station {station!r}; expected one of "
                         f"{sorted(_DEFAULT_OBJECTS)}", field="station")
    return parse_scenario({"station": station,
                           "objects": [{"name": n} for n in _DEFAULT_OBJECTS[station]]})


def placements(scenario: Scenario, *, path: str | None = None) -> list[Placement]:
    """Start poses of every object: explicit ones as given, the rest drawn with the seed.

    Random centres lie in the area (the arm's reach); footprints plus ``min_gap`` do not
    overlap (the random ones are redrawn together up to ``_RESTARTS`` times). Objects rest
    on the work surface (z = 0) unless a z is given. Raises InputError on an explicit
    overlap, a duplicate name, or when the random ones do not fit in the area.
    """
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
            z = obj.position[2] if len(obj.position) == 3 else spec.rest_z
            fixed.append(Placement(spec, (*obj.position[:2], z), obj.yaw, obj.mass or spec.mass))
    free = [o for o in scenario.objects if o.position is None]
    for _ in range(_RESTARTS):
        done = _draw(free, fixed, area, rp, rng)
        if done is not None:
            return sorted(done, key=lambda p: names.index(p.spec.name))
    raise InputError(f"cannot place {', '.join(o.name for o in free)} at random without "
                     f"overlaps in area {area}", path=path, field="random_placement.area")


_RESTARTS = 50


def _overlaps(spec: ObjectSpec, xy, done: list[Placement], gap: float) -> bool:
    return any(math.dist(xy, q.position[:2]) < spec.footprint_radius + q.spec.footprint_radius
               + gap for q in done)


def _draw(free, fixed, area, rp: RandomPlacement, rng) -> list[Placement] | None:
    """One attempt at placing ``free`` objects around ``fixed`` ones (None: no room)."""
    done = list(fixed)
    for obj in free:
        spec = get_object(obj.name)
        for _ in range(200):  # centres (where the tool goes) inside the area
            xy = (rng.uniform(*area[0]), rng.uniform(*area[1]))
            if not _overlaps(spec, xy, done, rp.min_gap):
                break
        else:
            return None
        yaw = rng.uniform(-math.pi, math.pi) if rp.random_yaw else obj.yaw
        done.append(Placement(spec, (xy[0], xy[1], spec.rest_z), yaw, obj.mass or spec.mass))
    return done
