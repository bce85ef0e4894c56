"""The severity fit's runs started beside the null's when the record points at a location
(diagnosis.core.model_runs, diagnosis.model.start_fit) are runs the fit would make: the diagnosis
is the same whether the guess is right, absent or wrong (a right guess's first run starts at the
depth a short run says, and its model-form runs sit there, so its sizes and intervals agree to
the fit's accuracy; a wrong guess's runs are not used)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import noisy

from epicycle import load_preset, simulate
from epicycle.config import Spall
from epicycle.diagnosis import diagnose
from epicycle.results import to_plain

#: what the fit's starting depth moves by its own accuracy
SIZES = (
    "severity",
    "severity_interval",
    "severity_noise_interval",
    "crack_equivalent",
    "te_area",
    "te_area_interval",
)


@pytest.fixture(scope="module")
def case():
    paper = load_preset("paper", {"solver.initial_state": "operating_point"})
    run = simulate(paper.with_defects(Spall(gear="ring", tooth=3, depth=8e-6)), 20.0, 4000.0)
    return paper, noisy(run, np.random.default_rng(3))


def diagnosis(case):
    paper, rec = case
    return to_plain(diagnose(rec, paper).as_dict())


def test_right_absent_and_wrong_guesses_give_one_diagnosis(case, monkeypatch):
    import epicycle.diagnosis.core as core

    used = []
    start_fit = core.start_fit
    monkeypatch.setattr(core, "start_fit", lambda *a: used.append(a[1]) or start_fit(*a))
    right = diagnosis(case)
    assert used == ["ring"] and right["location"] == "ring" and right["severity"] > 0
    monkeypatch.setattr(core, "GUESS_SCORE", np.inf)
    absent = diagnosis(case)
    assert used == ["ring"]  # no guess: no early run
    # the right guess's run starts at the depth a short run says (measured 0.09 % apart): the
    # same diagnosis but for the fit's own accuracy
    assert {k: v for k, v in right.items() if k not in SIZES} == {
        k: v for k, v in absent.items() if k not in SIZES
    }
    assert right["severity"] == pytest.approx(absent["severity"], rel=0.005)
    # the model-form runs at the scouted depth, not the one step's: the intervals as well, and the
    # crack (its fit stops on a step under 2 %, and is moved to the fitted depth at first order:
    # 1.4 % measured)
    for key in ("severity_interval", "te_area_interval"):
        assert right[key] == pytest.approx(absent[key], rel=0.01), key
    assert right["crack_equivalent"] == pytest.approx(absent["crack_equivalent"], rel=0.02)
    monkeypatch.setattr(core, "GUESS_SCORE", 3.0)
    monkeypatch.setattr(core, "likely_location", lambda *a: ("sun", 50.0))
    assert diagnosis(case) == absent and used == ["ring", "sun"]  # wrong: run, then not used


@pytest.mark.parametrize("guess", [True, False])
def test_a_fit_that_finds_no_size_gives_none(case, monkeypatch, guess):
    # a model run with no excess on the family: the fit has no size to give (fit_size None), with
    # or without runs started early; the rest of the diagnosis stands
    import epicycle.diagnosis.core as core
    import epicycle.diagnosis.severity as severity

    fit_size = severity.fit_size

    def no_spall(f, *a, **k):
        return None if f.__name__ == "spall" else fit_size(f, *a, **k)

    monkeypatch.setattr(severity, "fit_size", no_spall)
    if not guess:
        monkeypatch.setattr(core, "GUESS_SCORE", np.inf)
    got = diagnosis(case)
    assert got["location"] == "ring" and got["severity"] is None and got["severity_interval"] is None
