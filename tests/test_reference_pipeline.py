"""The runner's pipeline of a reference made on a thread of its own (issue 23): each viewpoint's
values can be read as soon as they arrive, while later ones are still being made; the whole set's
settings after :func:`settle_reference`; an error of the maker is raised where values are read.

No renders: the maker is a function driven by events, so the order is proved, not timed.
"""

from __future__ import annotations

import threading

import pytest

from grasspixel.experiment.records import Reference
from grasspixel.experiment.references import PendingReference, settle_reference

KEYS = [("iso3664", 1.0, 0.0), ("iso3664", 3.0, 0.0)]


def _maker(second_may_come: threading.Event, fail: bool = False):
    def make(on_view):
        on_view(KEYS[0], "series 1", "chart 1")
        second_may_come.wait()
        if fail:
            raise RuntimeError("the photographing process failed")
        on_view(KEYS[1], "series 3", "chart 3")
        return {k: f"series {int(k[1])}" for k in KEYS}, {k: f"chart {int(k[1])}" for k in KEYS}, {"kind": "spectral"}
    return make


def test_a_viewpoint_is_read_while_the_next_is_still_being_made():
    release = threading.Event()
    pending = PendingReference(KEYS, _maker(release))
    reference = Reference(pending.view_values("series"), pending.view_values("charts"))
    # keys, length and truth answer at once (the runner asks them before any value)
    assert list(reference.series) == KEYS and len(reference.charts) == 2 and bool(reference)
    assert KEYS[1] in reference.series
    assert reference.series[KEYS[0]] == "series 1" and reference.charts[KEYS[0]] == "chart 1"
    assert not pending.done  # the second viewpoint has not been made yet
    release.set()
    assert reference.series[KEYS[1]] == "series 3"
    settle_reference(reference)
    assert pending.done and reference.settings == {"kind": "spectral"}
    assert type(reference.series) is dict and reference.charts == {KEYS[0]: "chart 1", KEYS[1]: "chart 3"}


def test_an_error_of_the_maker_is_raised_where_a_value_is_waited_for():
    release = threading.Event()
    release.set()
    pending = PendingReference(KEYS, _maker(release, fail=True))
    reference = Reference(pending.view_values("series"), pending.view_values("charts"))
    with pytest.raises(RuntimeError, match="photographing process failed"):
        reference.series[KEYS[1]]
    with pytest.raises(RuntimeError, match="photographing process failed"):
        settle_reference(reference)


def test_a_reference_made_at_once_is_settled_as_it_is():
    reference = Reference({KEYS[0]: "s"}, {KEYS[0]: "c"}, settings={"kind": "rgb"})
    assert settle_reference(reference) is reference and reference.settings == {"kind": "rgb"}
