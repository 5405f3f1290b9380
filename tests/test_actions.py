"""The action grammar's one reading of targets and relations (planners.actions): what the
LLM grammar, the motion planner and the success judge all read."""
from __future__ import annotations

import pytest

from planners.actions import RELATION_ACROSS, RELATION_ALONG, RELATIONS, Action, Target


@pytest.mark.parametrize("text, places, expected", [
    ("front of table", {"front of table"}, Target(place="front of table")),
    ("front of table", set(), Target(reference="table", relation="front of")),
    ("left of red bowl", set(), Target(reference="red bowl", relation="left of")),
    ("behind blue block", set(), Target(reference="blue block", relation="behind")),
    ("next to Coke", set(), Target(reference="Coke", relation="next to")),
    ("on green block", set(), Target(reference="green block")),
    ("in green bowl", set(), Target(reference="green bowl")),
    ("green bowl", set(), Target(reference="green bowl")),
    ("recycling bin", {"recycling bin"}, Target(place="recycling bin")),
])
def test_a_target_is_read_once(text, places, expected):
    assert Target.parse(text, places) == expected


def test_actions_round_trip_as_data_and_as_entries():
    a = Action(("red block", "green block"), "left of blue bowl", "left")
    assert Action.from_dict(a.to_dict()) == a
    assert a.to_dict() == {"objects": ["red block", "green block"], "target": "left of blue bowl", "arm": "left"}
    assert Action.from_entry(a.to_entry()) == a and a.matches(a.to_entry())
    b = Action(("Coke",), "recycling bin")
    assert b.to_entry() == {"object": ["Coke"], "target": "recycling bin"}
    assert Action.from_entry({"object": "Coke", "target": "recycling bin"}) == b
    assert not b.matches({"object": "Coke", "target": "landfill bin"})
    assert not a.matches({**a.to_entry(), "arm": "right"})


LO, HI = RELATION_ALONG
EPS = 1e-4


@pytest.mark.parametrize("name, offset, holds", [
    # along the relation's direction: just inside and just outside its strip
    ("left of", (0, LO + EPS), True), ("left of", (0, LO - EPS), False),
    ("left of", (0, HI - EPS), True), ("left of", (0, HI + EPS), False),
    ("right of", (0, -0.1), True), ("right of", (0, 0.1), False),
    ("front of", (-0.1, 0), True), ("behind", (0.1, 0), True), ("behind", (-0.1, 0), False),
    # across it: less than along, and at most RELATION_ACROSS
    ("left of", (0.1 - EPS, 0.1), True), ("left of", (0.1 + EPS, 0.1), False),
    ("left of", (RELATION_ACROSS - EPS, 0.3), True), ("left of", (RELATION_ACROSS + EPS, 0.3), False),
    # next to: any side, by distance alone
    ("next to", (0.1, 0), True), ("next to", (0, -0.1), True), ("next to", (-0.07, 0.07), True),
    ("next to", (LO - EPS, 0), False), ("next to", (HI + EPS, 0), False),
])
def test_where_each_relation_holds(name, offset, holds):
    assert RELATIONS[name].holds(offset) is holds
