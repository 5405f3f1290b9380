"""The one table of movable objects and the SDF generated from it.

Every object of the paper's settings is a row of :data:`OBJECTS`: a primitive shape with a
realistic size and mass and a colour distinct from the others (perception segments by
colour). :func:`object_sdf` turns a row into SDF text (visual + collision + inertia); flat
bottoms carry small contact spheres at their corners so point contact rests without rocking.
``python -m station.package`` writes each row's SDF into the model package.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from calibration.errors import InputError

# Point-contact "feet" radius under flat bottoms (m), and a bowl's wall thickness.
_FOOT = 0.001
_BOWL_WALL = 0.006


@dataclass(frozen=True)
class ObjectSpec:
    """One movable object. ``shape`` is ``box`` (size = x, y, z), ``cylinder`` (radius,
    length; upright), ``rod`` (radius, length; a cylinder lying along x), ``sphere``
    (radius,) or ``bowl`` (radius, height). Mass in kg, ``rgb`` in [0, 1]."""

    name: str
    shape: str
    size: tuple[float, ...]
    rgb: tuple[float, float, float]
    mass: float
    sets: tuple[str, ...]

    @property
    def model_name(self) -> str:
        """The Drake model-instance name (no spaces): ``"peanut_butter"``."""
        return "".join(c if c.isalnum() else "_" for c in self.name.lower())

    @property
    def height(self) -> float:
        """Extent along z when resting on a flat surface (the body origin is its middle)."""
        s = self.size
        if self.shape == "box":
            return s[2]
        return 2 * s[0] if self.shape in ("rod", "sphere") else s[1]  # cylinder, bowl: length

    @property
    def extent(self) -> tuple[float, float, float]:
        """Full size along the body's x, y, z axes (m)."""
        s = self.size
        if self.shape == "box":
            return (s[0], s[1], s[2])
        if self.shape == "rod":
            return (s[1], 2 * s[0], 2 * s[0])
        return (2 * s[0], 2 * s[0], self.height)  # sphere, upright cylinder, bowl

    @property
    def rest_z(self) -> float:
        """Height of the body origin above a surface it rests on (feet included)."""
        return self.height / 2 + (0.0 if self.shape == "sphere" else _FOOT)

    @property
    def suction_z(self) -> float:
        """Height above the body origin of the surface a suction cup grips from above (the
        top, or a bowl's inner bottom)."""
        if self.shape == "bowl":
            return -self.height / 2 + _FOOT + _BOWL_WALL
        return self.height / 2

    @property
    def footprint_radius(self) -> float:
        """Radius of a circle covering the object seen from above (for placement)."""
        s = self.size
        if self.shape == "box":
            return math.hypot(s[0], s[1]) / 2
        if self.shape == "rod":
            return s[1] / 2
        return s[0]


def _o(name, shape, size, rgb, mass, *sets):
    return ObjectSpec(name, shape, tuple(size), tuple(rgb), mass, sets)


# Colours: near the real thing, >= 15 CIELAB units from every other object of the same set
# and >= 20 from the colours of its station (tests/test_station_perception.py checks).
OBJECTS: tuple[ObjectSpec, ...] = (
    # Tabletop (simulation) blocks and bowls; blocks also in the bimanual set.
    _o("red block", "box", (0.04, 0.04, 0.04), (0.85, 0.08, 0.08), 0.05, "tabletop", "bimanual"),
    _o("green block", "box", (0.04, 0.04, 0.04), (0.05, 0.75, 0.15), 0.05, "tabletop", "bimanual"),
    _o("yellow block", "box", (0.04, 0.04, 0.04), (0.90, 0.90, 0.10), 0.05, "tabletop", "bimanual"),
    _o("blue block", "box", (0.04, 0.04, 0.04), (0.10, 0.25, 0.90), 0.05, "tabletop"),
    _o("red bowl", "bowl", (0.07, 0.05), (1.00, 0.45, 0.45), 0.15, "tabletop"),
    _o("green bowl", "bowl", (0.07, 0.05), (0.55, 0.95, 0.50), 0.15, "tabletop"),
    _o("yellow bowl", "bowl", (0.07, 0.05), (0.75, 0.60, 0.05), 0.15, "tabletop"),
    _o("blue bowl", "bowl", (0.07, 0.05), (0.45, 0.65, 1.00), 0.15, "tabletop"),
    # The 28 toy food items (hardware tabletop sorting): likes.
    _o("corn", "rod", (0.02, 0.10), (1.00, 0.85, 0.35), 0.04, "food"),
    _o("avocado", "sphere", (0.03,), (0.22, 0.38, 0.08), 0.06, "food"),
    _o("celery", "box", (0.10, 0.025, 0.015), (0.65, 0.90, 0.45), 0.02, "food"),
    _o("carrot", "rod", (0.015, 0.10), (1.00, 0.45, 0.00), 0.03, "food"),
    _o("tomato", "sphere", (0.03,), (0.90, 0.15, 0.10), 0.05, "food"),
    _o("lettuce", "sphere", (0.035,), (0.45, 0.95, 0.25), 0.03, "food"),
    _o("apple", "sphere", (0.037,), (0.75, 0.02, 0.17), 0.15, "food", "kitchen"),
    _o("orange", "sphere", (0.037,), (1.00, 0.60, 0.00), 0.15, "food", "kitchen"),
    _o("pear", "sphere", (0.035,), (0.75, 0.85, 0.25), 0.12, "food"),
    _o("lemon", "sphere", (0.03,), (0.95, 1.00, 0.20), 0.08, "food"),
    _o("peanut butter", "cylinder", (0.04, 0.09), (0.50, 0.23, 0.20), 0.2, "food"),
    _o("sunny-side-up egg", "box", (0.08, 0.08, 0.01), (1.00, 1.00, 0.95), 0.02, "food"),
    _o("egg", "sphere", (0.022,), (0.80, 0.65, 0.50), 0.06, "food"),
    _o("pea", "rod", (0.012, 0.08), (0.30, 0.75, 0.15), 0.01, "food"),
    # Toy food: dislikes.
    _o("pretzel", "box", (0.07, 0.06, 0.015), (0.82, 0.42, 0.07), 0.01, "food"),
    _o("cracker", "box", (0.06, 0.06, 0.01), (0.93, 0.78, 0.50), 0.01, "food"),
    _o("waffle", "box", (0.09, 0.09, 0.015), (0.85, 0.60, 0.25), 0.03, "food"),
    _o("mustard", "cylinder", (0.025, 0.12), (0.80, 0.68, 0.00), 0.1, "food"),
    _o("ketchup", "cylinder", (0.025, 0.12), (0.55, 0.00, 0.05), 0.1, "food"),
    _o("pizza", "box", (0.10, 0.08, 0.01), (0.95, 0.50, 0.40), 0.03, "food"),
    _o("meat patty", "cylinder", (0.04, 0.015), (0.30, 0.16, 0.10), 0.05, "food"),
    _o("cheese", "box", (0.06, 0.06, 0.02), (1.00, 0.72, 0.10), 0.04, "food"),
    _o("chicken drumstick", "rod", (0.02, 0.09), (0.75, 0.45, 0.20), 0.05, "food"),
    _o("peach", "sphere", (0.032,), (1.00, 0.70, 0.55), 0.1, "food"),
    _o("mango", "sphere", (0.04,), (0.95, 0.40, 0.25), 0.2, "food", "bimanual"),
    _o("M&M", "box", (0.08, 0.05, 0.01), (0.20, 0.15, 0.70), 0.05, "food"),
    _o("Skittles", "box", (0.08, 0.05, 0.01), (0.80, 0.10, 0.45), 0.05, "food"),
    _o("donut", "cylinder", (0.04, 0.025), (1.00, 0.55, 0.75), 0.03, "food"),
    # The office kitchen's 18 objects (apple and orange above).
    _o("bottled water", "cylinder", (0.033, 0.21), (0.60, 0.90, 0.90), 0.5, "kitchen"),
    _o("bottled tea", "cylinder", (0.033, 0.21), (0.75, 0.45, 0.10), 0.5, "kitchen"),
    _o("orange soda", "cylinder", (0.033, 0.122), (1.00, 0.45, 0.00), 0.37, "kitchen"),
    _o("RedBull", "cylinder", (0.0265, 0.135), (0.25, 0.40, 0.65), 0.27, "kitchen"),
    _o("Coke", "cylinder", (0.033, 0.122), (0.85, 0.00, 0.05), 0.37, "kitchen"),
    _o("Pepsi", "cylinder", (0.033, 0.122), (0.00, 0.20, 0.75), 0.37, "kitchen"),
    _o("Sprite", "cylinder", (0.033, 0.122), (0.00, 0.55, 0.35), 0.37, "kitchen"),
    _o("rice chips", "box", (0.18, 0.13, 0.04), (0.95, 0.90, 0.60), 0.05, "kitchen"),
    _o("jalapeno chips", "box", (0.18, 0.13, 0.04), (0.65, 0.85, 0.10), 0.05, "kitchen"),
    _o("kettle chips", "box", (0.18, 0.13, 0.04), (0.90, 0.70, 0.20), 0.05, "kitchen"),
    _o("multigrain chips", "box", (0.18, 0.13, 0.04), (0.55, 0.40, 0.70), 0.05, "kitchen"),
    _o("energy bar", "box", (0.13, 0.04, 0.015), (0.60, 0.20, 0.15), 0.05, "kitchen"),
    _o("clean sponge", "box", (0.10, 0.07, 0.03), (0.95, 0.95, 0.25), 0.02, "kitchen"),
    _o("dirty sponge", "box", (0.10, 0.07, 0.03), (0.50, 0.45, 0.20), 0.03, "kitchen"),
    _o("metal bowl", "bowl", (0.08, 0.06), (0.83, 0.70, 0.88), 0.2, "kitchen"),
    _o("plastic bowl", "bowl", (0.08, 0.06), (0.30, 0.75, 0.85), 0.05, "kitchen"),
    # The bimanual set (blocks and mango above).
    _o("Coke can", "cylinder", (0.033, 0.122), (0.80, 0.05, 0.20), 0.37, "bimanual"),
    _o("Sprite can", "cylinder", (0.033, 0.122), (0.10, 0.55, 0.50), 0.37, "bimanual"),
    _o("green apple", "sphere", (0.037,), (0.50, 0.80, 0.20), 0.15, "bimanual"),
    _o("banana", "rod", (0.018, 0.18), (1.00, 0.88, 0.30), 0.12, "bimanual"),
    _o("pink plushie", "sphere", (0.05,), (1.00, 0.60, 0.80), 0.05, "bimanual"),
    _o("yellow plushie", "sphere", (0.05,), (1.00, 0.95, 0.55), 0.05, "bimanual"),
    _o("purple plushie", "sphere", (0.05,), (0.55, 0.25, 0.80), 0.05, "bimanual"),
)

_BY_NAME = {o.name: o for o in OBJECTS}


def get_object(name: str, *, field: str | None = None) -> ObjectSpec:
    """The spec of ``name``; InputError (naming ``field``) for an unknown object."""
    try:
        return _BY_NAME[name]
    except KeyError:
        raise InputError(f"unknown object {name!r}; known objects: "
                         f"{', '.join(sorted(_BY_NAME))}", field=field) from None


def objects_of(setting: str) -> tuple[ObjectSpec, ...]:
    """Objects tagged with ``setting`` (tabletop, food, kitchen, bimanual)."""
    return tuple(o for o in OBJECTS if setting in o.sets)


def _geometry(shape: str, size: tuple[float, ...]) -> str:
    if shape == "box":
        return f"<box><size>{size[0]} {size[1]} {size[2]}</size></box>"
    if shape == "sphere":
        return f"<sphere><radius>{size[0]}</radius></sphere>"
    return f"<cylinder><radius>{size[0]}</radius><length>{size[1]}</length></cylinder>"


def _parts(spec: ObjectSpec) -> list[tuple[str, tuple[float, ...], str]]:
    """(shape, size, pose) primitives making up the object, about its origin."""
    s = spec.size
    if spec.shape == "rod":
        return [("cylinder", s, "0 0 0 0 1.5707963 0")]
    if spec.shape != "bowl":
        return [(spec.shape, s, "0 0 0 0 0 0")]
    radius, height = s
    wall, n = _BOWL_WALL, 10
    # Base and walls clear the table by one foot radius more: only the feet touch it.
    lift = _FOOT
    parts = [("cylinder", (radius * 0.6, wall), f"0 0 {-height / 2 + lift + wall / 2} 0 0 0")]
    chord = 2 * radius * math.tan(math.pi / n)
    for k in range(n):
        a = 2 * math.pi * k / n
        r = radius - wall / 2
        parts.append(("box", (wall, chord, height - lift),
                      f"{r * math.cos(a):.5f} {r * math.sin(a):.5f} {lift / 2} 0 0 {a:.5f}"))
    return parts


def _feet(spec: ObjectSpec) -> list[tuple[float, float, float]]:
    """Contact spheres protruding _FOOT under a flat bottom (none for spheres): three per
    object, a tripod around the centre of mass -- statically stable with the fewest contacts
    (contact Jacobians dominate the solver's cost)."""
    s, z = spec.size, -spec.height / 2
    if spec.shape == "box":
        hx, hy = s[0] / 2 - _FOOT, s[1] / 2 - _FOOT
        return [(-hx, -hy, z), (-hx, hy, z), (hx, 0.0, z)]
    if spec.shape in ("cylinder", "bowl"):
        r = (s[0] * (0.6 if spec.shape == "bowl" else 1.0)) - _FOOT
        return [(r * math.cos(a), r * math.sin(a), z)
                for a in (k * 2 * math.pi / 3 for k in range(3))]
    if spec.shape == "rod":
        hx, hy = s[1] / 2 - _FOOT, s[0] * 0.3
        return [(-hx, -hy, z), (-hx, hy, z), (hx, 0.0, z)]
    return []


def _inertia(spec: ObjectSpec) -> tuple[float, float, float]:
    """Principal moments (ixx, iyy, izz) of the solid approximating the object."""
    m, s = spec.mass, spec.size
    if spec.shape == "box":
        x, y, z = s
        return (m * (y * y + z * z) / 12, m * (x * x + z * z) / 12, m * (x * x + y * y) / 12)
    if spec.shape == "sphere":
        i = 0.4 * m * s[0] ** 2
        return (i, i, i)
    r, length = s[0], s[1]
    axial, lateral = 0.5 * m * r * r, m * (3 * r * r + length * length) / 12
    return (axial, lateral, lateral) if spec.shape == "rod" else (lateral, lateral, axial)


def object_sdf(spec: ObjectSpec, *, mass: float | None = None) -> str:
    """SDF text of ``spec`` as a free body named ``body`` (``mass`` overrides the table)."""
    if mass is not None:
        spec = ObjectSpec(spec.name, spec.shape, spec.size, spec.rgb, mass, spec.sets)
    rgba = " ".join(f"{c:.3f}" for c in spec.rgb) + " 1"
    ixx, iyy, izz = _inertia(spec)
    shapes = []
    for k, (shape, size, pose) in enumerate(_parts(spec)):
        geo = _geometry(shape, size)
        shapes.append(f'<visual name="v{k}"><pose>{pose}</pose><geometry>{geo}</geometry>'
                      f"<material><diffuse>{rgba}</diffuse></material></visual>"
                      f'<collision name="c{k}"><pose>{pose}</pose><geometry>{geo}</geometry>'
                      "</collision>")
    for k, (x, y, z) in enumerate(_feet(spec)):
        shapes.append(f'<collision name="foot{k}"><pose>{x:.5f} {y:.5f} {z:.5f} 0 0 0</pose>'
                      f"<geometry><sphere><radius>{_FOOT}</radius></sphere></geometry>"
                      "</collision>")
    return (f'<?xml version="1.0"?><sdf version="1.7"><model name="{spec.model_name}">'
            f'<link name="body"><inertial><mass>{spec.mass}</mass><inertia>'
            f"<ixx>{ixx:.3e}</ixx><iyy>{iyy:.3e}</iyy><izz>{izz:.3e}</izz>"
            "<ixy>0</ixy><ixz>0</ixz><iyz>0</iyz></inertia></inertial>"
            f'{"".join(shapes)}</link></model></sdf>')


# What each object is, for a planner that cannot know it (a 270M model does not know that
# RedBull is caffeinated or that chips come in a bag): its kinds, properties, container and
# where it is thrown away. The one source of these words; the knowno planner's ``scene``
# formulation reads them through its ``facts`` input (``knowno_drake.scene_facts``).
PROPERTIES: dict[str, tuple[str, ...]] = {
    "bottled water": ("drink", "water", "bottle", "not sweet", "caffeine-free", "still",
                      "recyclable"),
    "bottled tea": ("drink", "tea", "bottle", "not sweet", "caffeinated", "still",
                    "recyclable"),
    "orange soda": ("drink", "soda", "can", "sweet", "caffeine-free", "fizzy", "recyclable"),
    "RedBull": ("drink", "energy drink", "can", "sweet", "caffeinated", "fizzy",
                "recyclable"),
    "Coke": ("drink", "soda", "cola", "can", "sweet", "caffeinated", "fizzy", "recyclable"),
    "Pepsi": ("drink", "soda", "cola", "can", "sweet", "caffeinated", "fizzy", "recyclable"),
    "Sprite": ("drink", "soda", "lemon-lime", "can", "sweet", "caffeine-free", "fizzy",
               "recyclable"),
    "rice chips": ("food", "snack", "chips", "bag", "crisp", "salty", "mild", "landfill"),
    "jalapeno chips": ("food", "snack", "chips", "bag", "crisp", "salty", "spicy",
                       "landfill"),
    "kettle chips": ("food", "snack", "chips", "bag", "crisp", "salty", "mild", "landfill"),
    "multigrain chips": ("food", "snack", "chips", "bag", "crisp", "salty", "whole-grain",
                         "mild", "landfill"),
    "apple": ("food", "fruit", "healthy", "sweet", "crisp", "compostable"),
    "orange": ("food", "fruit", "citrus", "healthy", "sweet", "compostable"),
    "energy bar": ("food", "snack", "bar", "wrapper", "filling", "landfill"),
    "clean sponge": ("sponge", "for cleaning", "clean", "landfill"),
    "dirty sponge": ("sponge", "for cleaning", "dirty", "used", "landfill"),
    "metal bowl": ("bowl", "container", "metal", "stove-safe", "not microwave-safe"),
    "plastic bowl": ("bowl", "container", "plastic", "microwave-safe", "not stove-safe"),
    "Coke can": ("drink", "soda", "cola", "can", "sweet", "caffeinated", "red"),
    "Sprite can": ("drink", "soda", "lemon-lime", "can", "sweet", "caffeine-free", "green"),
    "green apple": ("food", "fruit", "green"),
    "banana": ("food", "fruit", "yellow", "long"),
    "mango": ("food", "fruit", "tropical", "orange"),
    "red block": ("toy", "block", "cube", "red"),
    "green block": ("toy", "block", "cube", "green"),
    "yellow block": ("toy", "block", "cube", "yellow"),
    "blue block": ("toy", "block", "cube", "blue"),
    "red bowl": ("bowl", "container", "round", "red"),
    "green bowl": ("bowl", "container", "round", "green"),
    "yellow bowl": ("bowl", "container", "round", "yellow"),
    "blue bowl": ("bowl", "container", "round", "blue"),
    "pink plushie": ("toy", "plushie", "soft", "pink"),
    "yellow plushie": ("toy", "plushie", "soft", "yellow"),
    "purple plushie": ("toy", "plushie", "soft", "purple"),
}
assert set(PROPERTIES) <= set(_BY_NAME), set(PROPERTIES) - set(_BY_NAME)


def properties(name: str) -> tuple[str, ...]:
    """The words :data:`PROPERTIES` gives ``name`` (none for the toy food: in sorting the
    person's preferences decide, not what the item is)."""
    get_object(name)
    return PROPERTIES.get(name, ())
