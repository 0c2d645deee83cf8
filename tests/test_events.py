"""Typed events (issue 16, item 8): the names the patterns and the files use, parsed into keys at one
boundary and written back unchanged; the stepper's counters owned by each stepper.
"""

from __future__ import annotations

import pytest

from elastica_nlp import (
    CircularChannel,
    ClampMode,
    EventKey,
    EventKind,
    Friction,
    Stepper,
    Wall,
    WallMode,
    load_unload,
    sinusoid,
)
from elastica_nlp.drivers.records import path_from_record, path_to_record
from elastica_nlp.mechanics.equilibrium import PROFILE

CH = CircularChannel.from_degrees(150.0, 0.8)
FR = Friction(0.5, 1.0)

#: today's names (decision 4 of issue 16's phase): region 0 and span 0 as before
TODAY = [
    "separation",
    "point_to_line",
    "line_to_point",
    "release_C",
    "release_D",
    "release_inside",
    "slide_fwd",
    "slide_bwd",
    "slide_to_roll",
    "contact_outer",
    "contact_inner",
    "clamp_out",
    "clamp_in",
    "clamp_stick",
    "max_force",
    "fold",
    "fold_landing",
]


@pytest.fixture(scope="module")
def cycle():
    return load_unload(CH, FR, direction="push", dF=0.5)


@pytest.mark.parametrize("name", TODAY + ["separation@1", "slide_to_roll@3", "contact_inner@span2"])
def test_every_name_round_trips(name: str) -> None:
    key = EventKey.parse(name)
    assert key.name == name and str(key) == name
    assert EventKey.parse(key.name) == key and hash(EventKey.parse(name)) == hash(key)


def test_the_parts_of_a_name() -> None:
    assert EventKey.parse("separation") == EventKey(EventKind.SEPARATION, region=0)
    assert EventKey.parse("point_to_line@2") == EventKey(EventKind.POINT_TO_LINE, region=2)
    assert EventKey.parse("contact_outer") == EventKey.contact(Wall.OUTER, 0)
    assert EventKey.parse("contact_inner@span1") == EventKey(EventKind.CONTACT, wall=Wall.INNER, span=1)
    assert EventKey.parse("clamp_out") == EventKey(EventKind.CLAMP_OUT)
    assert EventKey.parse("max_force").region is None


@pytest.mark.parametrize(
    "name",
    ["dip", "", "contact", "contact_left", "separation@0", "contact_outer@span0", "contact_outer@2",
     "clamp_out@1", "slide_fwd@span1", "max_force@1", "Separation", "separation@-1"],
)  # fmt: skip
def test_unknown_and_non_canonical_names_are_refused(name: str) -> None:
    with pytest.raises(ValueError, match=f"unknown event name {name!r}"):
        EventKey.parse(name)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"kind": EventKind.SEPARATION}, "takes a region index"),
        ({"kind": EventKind.CLAMP_OUT, "region": 0}, "takes no region"),
        ({"kind": EventKind.CONTACT, "wall": Wall.OUTER}, "takes a wall and a span"),
        ({"kind": EventKind.FOLD, "wall": Wall.OUTER, "span": 0}, "takes no wall and no span"),
        ({"kind": EventKind.SEPARATION, "region": -1}, "region must be an integer >= 0"),
        ({"kind": EventKind.SEPARATION, "region": True}, "region must be an integer >= 0"),
    ],
)
def test_keys_are_validated(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        EventKey(**kwargs)


def test_what_a_kind_leads_to() -> None:
    """The friction mode an event switches, and the slip that cannot follow a slip."""
    assert [EventKind(k).wall_mode for k in ("slide_fwd", "slide_bwd", "slide_to_roll")] == [
        WallMode.SLIDE_FWD,
        WallMode.SLIDE_BWD,
        WallMode.ROLL,
    ]
    assert [EventKind(k).clamp_mode for k in ("clamp_out", "clamp_in", "clamp_stick")] == [
        ClampMode.SLIP_OUT,
        ClampMode.SLIP_IN,
        ClampMode.STICK,
    ]
    assert EventKind.SLIDE_FWD.not_followed_by is WallMode.SLIDE_BWD
    assert EventKind.CLAMP_IN.not_followed_by is ClampMode.SLIP_OUT
    assert {k for k in EventKind if k.slips_clamp} == {EventKind.CLAMP_OUT, EventKind.CLAMP_IN}
    geometric = ("separation", "point_to_line", "line_to_point", "contact", "fold")
    assert all(EventKind(k).wall_mode is None and EventKind(k).clamp_mode is None for k in geometric)


def test_region_outputs_carry_the_region_suffix() -> None:
    """Region 0 has today's names, region k >= 1 the suffix _{k+1} (decision 3)."""
    assert EventKey(EventKind.SEPARATION, region=0).output("R_C") == "R_C"
    assert EventKey(EventKind.SLIDE_TO_ROLL, region=1).output("S") == "S_2"


def test_a_paths_events_are_keys_and_its_files_keep_the_names(cycle) -> None:
    """Every event function of every branch and every event of the Fig. 5 cycle is a key; the
    summary and the record write today's names, and a record read back has the same keys."""
    st = Stepper(CH, FR, control="force")
    for r in cycle.results:
        assert all(isinstance(k, EventKey) for k in st.locator.events(r)), r.label
    assert all(isinstance(e.key, EventKey) for e in cycle.events)
    names = [e["kind"] for e in cycle.summary()["events"]]
    assert names == [e.key.name for e in cycle.events] and set(names) <= set(TODAY)
    assert {"contact_outer", "point_to_line", "max_force"} <= set(names)
    again = path_from_record(path_to_record(cycle))
    assert [e.key for e in again.events] == [e.key for e in cycle.events]


def test_a_record_with_an_unknown_event_name_is_refused(cycle) -> None:
    rec = path_to_record(cycle)
    rec["events"][0]["kind"] = "contact_left"
    with pytest.raises(ValueError, match="path event 0 kind: unknown event name 'contact_left'"):
        path_from_record(rec)


def test_each_stepper_counts_its_own_solves(cycle) -> None:
    """The counters belong to the stepper of a path (there is no module counter): its solves are the
    solver's calls, its accepted steps the path's equilibria after the start, its events the path's."""
    before = cycle.stats.as_dict()
    PROFILE.clear()
    other = sinusoid(CH, FR, amplitude=0.2, cycles=0.25, steps_per_quarter=2)
    calls = PROFILE["calls"]
    assert cycle.stats.as_dict() == before  # another path's solves are not counted here
    s = other.stats
    assert s.solves == calls and s.start == 1
    assert s.accepted == len(other.results) - 1 and s.events == len(other.events)
