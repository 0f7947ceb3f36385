"""Lesson 12's sweep app (workbench.viz.sweep) and the sweep it ships (lessons/data/sweeps/).

The app is driven as a student would (dropdowns, the case slider) on the
shipped table; the data are checked against the spec that made them.
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from workbench import sweep  # noqa: E402
from workbench.errors import ParameterError  # noqa: E402
from workbench.viz import apps  # noqa: E402
from workbench.viz import sweep as vsweep  # noqa: E402

pytest.importorskip("pandas")

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "lessons" / "data" / "sweeps" / "eagle-cruise-x3-wv-seeds"


@pytest.fixture(scope="module")
def table():
    return vsweep.load_sweep(SHIPPED)


def test_the_shipped_sweep_is_its_spec_s_every_case(table):
    spec = sweep.load_spec("eagle-cruise-x3-wv-seeds")
    assert len(table) == spec.n_cases == 36
    assert (table["status"] == "ok").all()
    assert sorted(table["lift.x3_deg"].unique()) == [10, 12.5, 15, 20]
    assert sorted(table["w_v"].unique()) == [1, 10, 100]
    assert sorted(table["seed"].unique()) == [0, 1, 2] and set(table["iterations"]) == {1000}
    records = sorted(p.stem for p in (SHIPPED / "cases").glob("*.json"))
    assert records == sorted(table["case"]), "the folder holds exactly the table's cases"
    assert table.attrs["made"]["made_by"] == "scripts/make_lesson12_data.py"
    # the CSV and the Parquet hold the same table
    import pandas

    csv = pandas.read_csv(SHIPPED / "sweep.csv")
    assert np.allclose(csv["cruise_wingbeat_frequency_hz"], table["cruise_wingbeat_frequency_hz"])
    size = sum(p.stat().st_size for p in SHIPPED.rglob("*") if p.is_file())
    assert size < 1_000_000, f"{size} bytes shipped"


def test_a_record_holds_the_summary_the_table_was_made_from(table):
    row = table.iloc[0]
    record = json.loads((SHIPPED / "cases" / f"{row['case']}.json").read_text())
    assert record["numbers"]["cruise_wingbeat_frequency_hz"] == pytest.approx(row["cruise_wingbeat_frequency_hz"])
    assert record["parameters"]["lift.x3_deg"] == row["lift.x3_deg"]


def test_columns_offered(table):
    columns = vsweep.sweep_columns(table)
    assert columns["hue"] == ["lift.x3_deg", "w_v", "seed"]
    assert columns["x"][:3] == ["lift.x3_deg", "w_v", "seed"]
    assert "cruise_wingbeat_frequency_hz" in columns["y"] and "cruise_mechanical_power_w" in columns["y"]
    assert "iterations" not in columns["x"] and "pennycuick_1996_hz" not in columns["y"]  # one value only
    assert "case" not in columns["y"] and "lift.x3_deg" not in columns["y"]


def test_the_case_slider_moves_only_the_ring(table):
    app = vsweep.explore_sweep(table)
    draws = app.blitter.full_draws
    before = app.png
    for k in (1, 2, 3):
        app.controls["case"].value = k
        row = table.iloc[k]
        x, y = app.moving[0].get_data()
        assert (x[0], y[0]) == pytest.approx((row["lift.x3_deg"], row["cruise_wingbeat_frequency_hz"]))
        assert f"case {k}</b>" in app.readout.value and f"seed = {row['seed']}" in app.readout.value
    assert app.blitter.full_draws == draws, "a case's ring is blitted, the axes stay"
    assert app.png != before
    assert max(app.update_seconds[1:]) < 0.3


def test_the_dropdowns_redraw_the_axes(table):
    app = vsweep.explore_sweep(table)
    ax = app.figure.axes[0]
    with app.hold():
        app.controls["x"].value = "w_v"
        app.controls["y"].value = "cruise_mechanical_power_w"
        app.controls["hue"].value = "lift.x3_deg"
    assert ax.get_xscale() == "log" and ax.get_xlabel() == "w_v"
    assert ax.get_ylabel() == "cruise joint power (W)"
    assert [t.get_text() for t in ax.get_legend().get_texts()] == [f"lift.x3_deg = {v}" for v in ("10", "12.5", "15", "20")]
    assert not apps.small_texts(app.figure), "every text reads at 9 pt or more"
    app.controls["hue"].value = vsweep.NO_HUE
    assert ax.get_legend() is None
    app.controls["x"].value = "cruise_wingbeat_frequency_hz"
    app.controls["y"].value = "cruise_wingbeat_frequency_hz"
    assert "a column other than x" in app.status.value  # refused, the last figure stays


def test_a_failed_case_shows_in_the_readout(table):
    broken = table.copy()
    broken.loc[2, "status"] = "failed"
    broken.loc[2, "error_type"], broken.loc[2, "error_message"] = "RuntimeError", "diverged"
    app = vsweep.explore_sweep(broken)
    app.controls["case"].value = 2
    assert "RuntimeError: diverged" in app.readout.value
    assert len(app.moving[0].get_data()[0]) == 0 and "case 2: failed" in app.moving[1].get_text()


def test_load_sweep_names_what_it_needs(tmp_path):
    with pytest.raises(ParameterError, match="sweep.parquet or sweep.csv"):
        vsweep.load_sweep(tmp_path)
