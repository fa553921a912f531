"""Lives solved before any motion that share a robot on one stand: when a later life finds no solution
with the base an earlier one chose, the earlier lives are solved again with the base the later one
wants (:func:`trussmp.assembly.bases.rebase`)."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from trussmp.assembly import bases as tp
from trussmp.assembly.execute import Unsolvable


def _world(monkeypatch, wants: dict[str, set[str]], free_choice: dict[str, str]):
    """Lives m1, m2, m3 with robot r1 on node 2 throughout (r2 on 5 for m1 only); life m solves with
    r1's base in ``wants[m]``, a free base taking ``free_choice[m]``; the solver's calls recorded."""
    calls: list[tuple[str, str | None]] = []

    def lives_of(search, life, actors, slot):
        calls.append((life.name, actors["r1"].base))
        b = actors["r1"].base
        if b is None:
            actors["r1"].base = b = free_choice[life.name]
        if b not in wants[life.name]:
            raise Unsolvable(f"{life.name}: no seat with base {b}", ("r1", 0))
        yield f"{life.name}@{b}"

    monkeypatch.setattr(tp, "lives_of", lives_of)
    monkeypatch.setattr(tp, "SiteSearch", lambda *a, **k: None)
    monkeypatch.setattr(tp, "rack_list", lambda *a: [])
    lives = {"m1": SimpleNamespace(name="m1", stands={"r1": 2, "r2": 5}),
             "m2": SimpleNamespace(name="m2", stands={"r1": 2}),
             "m3": SimpleNamespace(name="m3", stands={"r1": 2})}
    actors = {"r1": SimpleNamespace(base="B0"), "r2": SimpleNamespace(base="C0")}
    # m1 chose r1's base B0 (r1 had none before it); m2 kept it; m3 fails with it
    pre = {"m1": ("t0", {"r1": None, "r2": None}), "m2": ("t1", {"r1": "B0", "r2": "C0"}),
           "m3": ("t2", {"r1": "B0", "r2": "C0"})}
    return lives, actors, pre, calls


def _rebase(lives, actors, pre, name="m3"):
    gens: dict = {}
    got = tp.rebase(["m1", "m2", "m3"], name, "r1", lives, gens, actors, pre, "t2", {}, 0.005, None,
                     SimpleNamespace(handover_samples=1), {"m1": 0, "m2": 0, "m3": 0})
    return got, gens


def test_the_lives_since_the_base_was_chosen_are_solved_again_with_the_base_the_failing_one_wants(monkeypatch):
    lives, actors, pre, calls = _world(monkeypatch, {"m1": {"B0", "B1"}, "m2": {"B0", "B1"}, "m3": {"B1"}},
                                       {"m1": "B0", "m2": "B0", "m3": "B1"})
    got, gens = _rebase(lives, actors, pre)
    assert got is not None and set(got) == {"m1", "m2", "m3"}
    assert [got[m][0] for m in ("m1", "m2", "m3")] == ["m1@B1", "m2@B1", "m3@B1"]
    assert got["m1"][1] == {"r1": "B1", "r2": None}  # r2's base as it was before m1 (its own choice: none here)
    assert set(gens) == {"m1", "m2", "m3"}  # their candidates from now on come from the new solves
    # m3 first with r1 free (its wanted base), then m1, m2, m3 in order with r1's base fixed to it
    assert calls == [("m3", None), ("m1", "B1"), ("m2", "B1"), ("m3", "B1")]
    assert actors["r1"].base == "B1"
    # a later re-basing starts from the bases the new solves started from
    assert pre["m2"] == ("t1", {"r1": "B1", "r2": None}) and pre["m3"] == ("t2", {"r1": "B1", "r2": None})
    assert pre["m1"] == ("t0", {"r1": None, "r2": None})  # m1 still the life that chooses r1's base


@pytest.mark.parametrize("wants", [
    {"m1": {"B0"}, "m2": {"B0", "B1"}, "m3": {"B1"}},   # the life that chose the base cannot take the wanted one
    {"m1": {"B0", "B1"}, "m2": {"B0"}, "m3": {"B1"}},   # a life in between cannot
    {"m1": {"B0", "B1"}, "m2": {"B0", "B1"}, "m3": set()},  # the failing life has no solution with a free base
])
def test_no_rebase_leaves_every_base_as_it_was(monkeypatch, wants):
    lives, actors, pre, _calls = _world(monkeypatch, wants, {"m1": "B0", "m2": "B0", "m3": "B1"})
    got, gens = _rebase(lives, actors, pre)
    assert got is None and gens == {}
    assert actors["r1"].base == "B0" and actors["r2"].base == "C0"


def test_a_robot_that_changed_stands_since_its_base_was_chosen_is_not_rebased(monkeypatch):
    lives, actors, pre, calls = _world(monkeypatch, {"m1": {"B0", "B1"}, "m2": {"B0", "B1"}, "m3": {"B1"}},
                                       {"m1": "B0", "m2": "B0", "m3": "B1"})
    lives["m2"].stands = {"r1": 7}
    got, _gens = _rebase(lives, actors, pre)
    assert got is None and calls == [] and actors["r1"].base == "B0"


def test_the_failing_life_s_later_bases_are_tried_when_the_first_serves_no_earlier_life(monkeypatch):
    """m3's solutions with r1 free choose B1, then B1 again, then B2; m1 takes only B2: re-basing tries B1
    (m1 fails with it), then B2, and stops at REBASE_BASES distinct bases."""
    lives, actors, pre, calls = _world(monkeypatch, {}, {})
    wants = {"m1": {"B0", "B2"}, "m2": {"B0", "B1", "B2"}, "m3": {"B1", "B2"}}

    def lives_of(search, life, actors, slot):
        calls.append((life.name, actors["r1"].base))
        if actors["r1"].base is None:  # a free base: each solution sets the base it chose
            for b in ("B1", "B1", "B2", "B3", "B4", "B5", "B6"):
                actors["r1"].base = b
                yield f"{life.name}@{b}"
            return
        if actors["r1"].base not in wants[life.name]:
            raise Unsolvable(f"{life.name}: no seat with base {actors['r1'].base}", ("r1", 0))
        yield f"{life.name}@{actors['r1'].base}"

    monkeypatch.setattr(tp, "lives_of", lives_of)
    got, _gens = _rebase(lives, actors, pre)
    assert got is not None and [got[m][0] for m in ("m1", "m2", "m3")] == ["m1@B2", "m2@B2", "m3@B2"]
    assert calls == [("m3", None), ("m1", "B1"), ("m1", "B2"), ("m2", "B2"), ("m3", "B2")]
    assert actors["r1"].base == "B2"
    # with m1 taking none of them, each of the first REBASE_BASES distinct bases is tried once, then none
    lives, actors, pre, calls = _world(monkeypatch, {}, {})
    wants["m1"] = {"B0"}
    monkeypatch.setattr(tp, "lives_of", lives_of)
    got, _gens = _rebase(lives, actors, pre)
    assert got is None and actors["r1"].base == "B0"
    assert [c for c in calls if c[0] == "m1"] == [("m1", f"B{i}") for i in range(1, tp.REBASE_BASES + 1)]


def _first_sites(monkeypatch, wants, free_choice):
    lives, actors, _pre, calls = _world(monkeypatch, wants, free_choice)
    for lf in lives.values():
        lf.after_walk, lf.ends = False, (1, 2)
    monkeypatch.setattr(tp, "with_strut", lambda t, a, b: f"{t}+")
    actors["r1"].base = actors["r2"].base = None
    tp.first_sites(lives, "t0", actors, {}, 0.005, None, SimpleNamespace(handover_samples=1),
                    {"m1": 0, "m2": 0, "m3": 0})
    return actors, calls


def test_the_first_solve_that_predicts_bases_re_bases_and_leaves_out_what_it_cannot_solve(monkeypatch):
    """Before the leading walks the lives are solved once to predict the bases of the robots that stay:
    a life the earlier bases leave unsolved is re-based there too, and one that solves only with a base no
    earlier life takes is left out of the prediction (solved for good later) instead of ending the round."""
    actors, calls = _first_sites(monkeypatch, {"m1": {"B0", "B1"}, "m2": {"B1"}, "m3": {"B2"}},
                                 {"m1": "B0", "m2": "B1", "m3": "B2"})
    assert actors["r1"].base == "B1"  # m2 re-based m1 to the base it wants
    # m2 fails with B0, solves with r1 free (so the bases are to blame), then is re-based: m1 with B1
    assert calls[:5] == [("m1", None), ("m2", "B0"), ("m2", None), ("m2", None), ("m1", "B1")]
    assert ("m3", "B1") in calls and ("m1", "B2") in calls  # m3 failed, solved free, m1 refused its base


def test_a_life_the_first_solve_cannot_solve_with_any_base_ends_the_round_with_its_reason(monkeypatch):
    with pytest.raises(Unsolvable, match="m3: no seat"):
        _first_sites(monkeypatch, {"m1": {"B0", "B1"}, "m2": {"B0"}, "m3": set()},
                     {"m1": "B0", "m2": "B0", "m3": "B1"})
