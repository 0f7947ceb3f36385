"""Lesson 04's whole-bird app (workbench.viz.polar): it follows the point editor, redraws fast, flies on a button (§4.4, issue 14)."""

from __future__ import annotations

import numpy
import pytest

from workbench.birds import load_bird
from workbench.polar import glide_polar, tethered_forces

EAGLE = load_bird("eagle")


@pytest.fixture(scope="module")
def apps():
    from workbench.viz.aero import explore_lift_and_drag
    from workbench.viz.polar import explore_bird_polar

    explorer = explore_lift_and_drag("eagle")
    return explorer, explore_bird_polar(explorer)


def test_the_app_shows_the_edited_curves_beside_the_birds_own(apps, capsys):
    explorer, app = apps
    assert app.glide.best_glide() == glide_polar("eagle").best_glide()
    explorer.lift_sliders[3][1].value = 1.3  # x3, the stall peak, from 1.8 down to 1.3
    edited = EAGLE.with_curves(lift=EAGLE.lift.with_point(3, value=1.3))
    assert app.beat.mean_lift == pytest.approx(tethered_forces(edited).mean_lift, rel=1e-12)
    assert app.glide.best_glide() == glide_polar(edited).best_glide()
    assert app.beat.mean_lift < tethered_forces("eagle").mean_lift
    assert f"{tethered_forces(edited).lift_to_weight:.3f}" in app.readout.value
    capsys.readouterr()


def test_the_app_redraws_only_its_curves_on_point_moves(apps, capsys):
    explorer, app = apps
    explorer.lift_sliders[3][1].value = 1.5
    full_draws = app.blitter.full_draws
    for value in (1.45, 1.4, 1.35):
        explorer.lift_sliders[3][1].value = value
    assert app.blitter.full_draws == full_draws, "small point moves keep the axes (the fast path)"
    assert len(app.update_seconds) >= 4 and numpy.all(numpy.isfinite(app.update_seconds))
    from workbench.viz.apps import MIN_TEXT_PT, small_texts

    assert small_texts(app.figure) == [], f"texts below {MIN_TEXT_PT} pt on screen"
    capsys.readouterr()


def test_the_app_follows_a_new_bird(apps, capsys):
    explorer, app = apps
    explorer.bird.value = "sparrow"
    assert app.beat.weight == pytest.approx(tethered_forces("sparrow").weight)
    assert "sparrow" in app.readout.value
    explorer.bird.value = "eagle"
    capsys.readouterr()


def test_the_button_flies_the_edited_and_the_original_curves(apps, capsys):
    from workbench.viz.polar import flight_settings

    explorer, app = apps
    assert flight_settings()["mode"] == "interpreted"  # the tests' fast mode: no compile
    explorer.lift_sliders[3][1].value = 1.4
    original, edited = app.fly()
    beats = flight_settings()["beats"]
    assert len(original.deviations) == len(edited.deviations) == beats
    assert original.deviations != edited.deviations, "the edited curves change the flight"
    assert "deviation at the end (m)" in app.flight_box.value and f"{edited.final_deviation:.2f}" in app.flight_box.value
    again, _ = app.fly()
    assert again is original, "the original flight is flown once per bird"
    capsys.readouterr()
