"""The registry of laws (core/laws.py): every law has what its consumers need, and the lists,
labels, messages and tables elsewhere derive from it (a fake law added to the registry shows up)."""

from __future__ import annotations

import dataclasses

import pytest

from ftsmc.app.dashboard.model.state import variants
from ftsmc.app.views.phase import regions_law, rival_laws
from ftsmc.core import laws, layout
from ftsmc.core.bounds import (
    THEOREM2_CONTROLLERS,
    has_theorem2_bounds,
    lemma1_bound,
    lemma2_bound,
    lemma3_bound,
    theorem2_bounds,
)
from ftsmc.core.model import CONTROLLERS, GAIN_NAMES, derived_label
from ftsmc.core.overrides import OVERRIDE_HELP, apply_overrides, override_help
from ftsmc.core.presets import load_preset
from ftsmc.core.scenario import ScenarioError

_LEMMA = {1: lemma1_bound, 2: lemma2_bound, 3: lemma3_bound}


def test_every_law_has_what_its_consumers_need():
    assert CONTROLLERS == tuple(x.name for x in laws.LAWS)
    assert layout.CONTROLLER_IDS == {x.name: x.id for x in laws.LAWS}
    # the kernel's constants are the registry's ids, unchanged (traces depend on them)
    assert (layout.NFNTSMC, layout.FNTSMC, layout.NTSMC, layout.SMC, layout.SMC_BL, layout.STA) == (0, 1, 2, 3, 4, 5)
    assert len({x.id for x in laws.LAWS}) == len(laws.LAWS) == len({x.label for x in laws.LAWS})
    for x in laws.LAWS:
        assert x.gains and set(x.gains) <= set(GAIN_NAMES), x.name
        assert x.surface_lemma in (1, 2, 3, None) and x.reaching_lemma in (1, 2, 3, None)
        assert x.surface_family in ("regions", "power", "linear")
        assert x.hint and x.equation and x.label
        assert derived_label(x.name, False) == x.label and derived_label(x.name, True) == x.label + "-ADO"
        assert has_theorem2_bounds(x.name) == (x.surface_lemma is not None)
    assert THEOREM2_CONTROLLERS == ("nfntsmc", "fntsmc", "ntsmc")
    assert not has_theorem2_bounds("nope")


def test_bounds_follow_each_laws_lemmas():
    g = (2.0, 1.5, 1.4, 0.6)
    for x in laws.LAWS:
        if x.surface_lemma is None:
            with pytest.raises(ValueError, match="expected nfntsmc, fntsmc or ntsmc"):
                theorem2_bounds(*g, *g, controller=x.name)
            continue
        b = theorem2_bounds(*g, *g, controller=x.name)
        assert b.sliding == _LEMMA[x.surface_lemma](*g) and b.reaching == _LEMMA[x.reaching_lemma](*g)
    # the printed reaching term of (53)/(55) is Lemma 2's system
    assert theorem2_bounds(*g, *g, controller="nfntsmc", reaching_as_printed=True).reaching == lemma2_bound(*g)


def test_lookup_names_every_law():
    assert laws.law("fntsmc").label == "FNTSMC"
    with pytest.raises(ValueError) as exc:
        laws.law("pid")
    assert "nfntsmc, fntsmc, ntsmc, smc, smc_bl or sta" in str(exc.value)
    assert laws.one_of(["a"]) == "a" and laws.one_of(["a", "b", "c"]) == "a, b or c"


def test_derived_lists_match_the_registry():
    assert "controller=nfntsmc|fntsmc|ntsmc|smc|smc_bl|sta " in OVERRIDE_HELP
    assert [v.label for v in variants()] == ["NFNTSMC-ADO", "NFNTSMC", "FNTSMC", "NTSMC", "SMC", "SMC-BL", "STA"]
    assert regions_law() == "nfntsmc"
    # smc, smc_bl and sta share the linear surface: drawn once
    assert [x.name for x in rival_laws()] == ["fntsmc", "ntsmc", "smc"]


def test_a_new_law_shows_up_everywhere(monkeypatch):
    fake = dataclasses.replace(laws.law("ntsmc"), name="fake_law", label="FAKE-LAW", id=9, hint="a test law",
                               observer_equation="(58) + (18)")
    monkeypatch.setitem(laws._REGISTRY, "fake_law", fake)
    monkeypatch.setitem(laws.IDS, "fake_law", fake.id)
    assert "|sta|fake_law " in override_help()
    assert laws.label("fake_law", True) == "FAKE-LAW-ADO"
    assert has_theorem2_bounds("fake_law")
    assert [(v.label, v.observer) for v in variants()[-2:]] == [("FAKE-LAW-ADO", True), ("FAKE-LAW", False)]
    assert rival_laws()[-1].name == "fake_law"
    with pytest.raises(ValueError, match="sta or fake_law"):
        laws.law("pid")


def test_messages_name_the_bounded_laws():
    sc = apply_overrides(load_preset("vdp-test1"), ["t_final=0.1", "controller=smc"])
    from ftsmc.core.tune import check_metric
    with pytest.raises(ScenarioError, match="choose a run of nfntsmc, fntsmc or ntsmc"):
        check_metric(sc, 0, "bound_reaching", "--minimize")
