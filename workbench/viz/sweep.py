"""Lesson 12's sweep table and its app: any column against any other, one line per value of a third.

:func:`load_sweep` reads a sweep's folder (``sweep.parquet``, else
``sweep.csv``, as :func:`workbench.sweep.run_sweep` writes them);
:func:`explore_sweep` is an app (:mod:`workbench.viz.apps`) over such a
table: dropdowns pick x, y and the colour (hue) among its columns, the
figure is :func:`workbench.sweep.plot` (x on a log axis when its values
span more than a factor 30, as w_v's 1, 10, 100 do), and a slider steps through the
cases, one at a time, ringed in the figure with its parameters and
numbers below.
"""

from __future__ import annotations

import html
import json
from pathlib import Path

import ipywidgets as widgets
import numpy

from workbench.errors import ParameterError
from workbench.viz.apps import app_figure, enlarge_small_texts, make_app

__all__ = ["load_sweep", "sweep_columns", "explore_sweep"]

#: The columns that say what a case is, not what it gave (never offered as y).
_IDENTITY = ("case", "bird", "scenario", "status", "flight_status", "error_type", "error_message")
#: The hue dropdown's entry for "no colouring".
NO_HUE = "(none)"
#: A column with more distinct values than this is not offered as the hue.
MAX_HUE_VALUES = 8


def load_sweep(folder):
    """The table of the sweep in ``folder`` (a pandas DataFrame): its ``sweep.parquet``, or ``sweep.csv`` without pyarrow.

    ``attrs["made"]`` holds the folder's ``made.json`` (how and when the data
    were made) when there is one.
    """
    import pandas

    folder = Path(folder)
    parquet, csv = folder / "sweep.parquet", folder / "sweep.csv"
    if not parquet.is_file() and not csv.is_file():
        raise ParameterError("folder", str(folder), "a sweep's folder, holding sweep.parquet or sweep.csv (workbench sweep --out)")
    try:
        frame = pandas.read_parquet(parquet) if parquet.is_file() else pandas.read_csv(csv)
    except ImportError:  # no pyarrow: the CSV holds the same table
        frame = pandas.read_csv(csv)
    made = folder / "made.json"
    if made.is_file():
        frame.attrs["made"] = json.loads(made.read_text())
    return frame


def _parameters(frame) -> list:
    """The table's parameter columns: between ``scenario`` and ``status``, as :func:`workbench.sweep.table` lays them out."""
    columns = list(frame.columns)
    if "scenario" in columns and "status" in columns:
        return columns[columns.index("scenario") + 1 : columns.index("status")]
    return []


def sweep_columns(frame) -> dict:
    """The columns the app offers: ``{"x": [...], "y": [...], "hue": [...]}``.

    x: the parameters and ``bird`` that take more than one value, then every
    other numeric column that does; y: the numeric columns that are not
    parameters and take more than one value; hue: the parameters and ``bird``
    with 2 to :data:`MAX_HUE_VALUES` values.
    """
    import pandas

    def varies(name):
        return frame[name].dropna().nunique() > 1

    def numeric(name):
        return pandas.api.types.is_numeric_dtype(frame[name]) and not pandas.api.types.is_bool_dtype(frame[name])

    parameters = [p for p in ["bird", *_parameters(frame)] if p in frame.columns and varies(p)]
    numbers = [c for c in frame.columns if c not in _IDENTITY and c not in _parameters(frame) and numeric(c) and varies(c)]
    hue = [p for p in parameters if frame[p].dropna().nunique() <= MAX_HUE_VALUES]
    return {"x": parameters + numbers, "y": numbers, "hue": hue}


def _text(value) -> str:
    if isinstance(value, float) and numpy.isfinite(value) and value != int(value):
        return f"{value:.4g}"
    if isinstance(value, float) and numpy.isfinite(value):
        return f"{int(value)}"
    return str(value)


def _wide(values) -> bool:
    """A numeric column of positive values spanning more than a factor 30: shown on a log axis."""
    import pandas

    if not pandas.api.types.is_numeric_dtype(values) or pandas.api.types.is_bool_dtype(values):
        return False
    finite = values[numpy.isfinite(values.astype(float))]
    return bool(len(finite) and finite.min() > 0 and finite.max() / finite.min() > 30)


def _position(frame, x: str, value):
    """Where :func:`workbench.sweep.plot` puts ``value`` on the x axis (a category's index for a non-numeric column)."""
    import pandas

    if pandas.api.types.is_numeric_dtype(frame[x]) and not pandas.api.types.is_bool_dtype(frame[x]):
        return float(value)
    levels = sorted(frame[x].dropna().unique().tolist(), key=lambda v: (str(type(v)), v))
    return float(levels.index(value))


def explore_sweep(frame, x=None, y="cruise_wingbeat_frequency_hz", hue=None, figsize=(8.0, 4.6)):
    """An app over a sweep's table: x, y and hue dropdowns, the figure of :func:`workbench.sweep.plot`, a case slider.

    Parameters
    ----------
    frame : pandas.DataFrame
        A sweep's table (:func:`load_sweep`, :func:`workbench.sweep.run_sweep`).
    x, y, hue : str, optional
        The first choices (default: the first parameter, the cruise
        frequency, the parameter with the fewest values other than x).
    figsize : (float, float)
        Inches at the apps' 80 dpi.

    Returns
    -------
    workbench.viz.apps.WidgetAppBox
        ``controls``: ``x``, ``y``, ``hue`` (dropdowns) and ``case`` (a
        slider over the table's rows); the ringed case's parameters and
        numbers in ``readout``.
    """
    from workbench import sweep

    columns = sweep_columns(frame)
    if not columns["x"] or not columns["y"]:
        raise ParameterError("frame", f"{len(frame)} rows", "a sweep table with a varied parameter and a varied number (sweep.table)")
    x = x or columns["x"][0]
    if hue is None:
        others = sorted((h for h in columns["hue"] if h != x), key=lambda h: frame[h].nunique())
        hue = others[0] if others else NO_HUE
    for name, value, allowed in (("x", x, columns["x"]), ("y", y, columns["y"]), ("hue", hue, [NO_HUE, *columns["hue"]])):
        if value not in allowed:
            raise ParameterError(name, value, f"one of the table's columns {allowed}")
    layout = {"width": "300px"}
    style = {"description_width": "40px"}
    controls = {
        "x": widgets.Dropdown(options=columns["x"], value=x, description="x", layout=layout, style=style),
        "y": widgets.Dropdown(options=columns["y"], value=y, description="y", layout=layout, style=style),
        "hue": widgets.Dropdown(options=[NO_HUE, *columns["hue"]], value=hue, description="colour", layout=layout, style={"description_width": "56px"}),
        "case": widgets.IntSlider(value=0, min=0, max=len(frame) - 1, step=1, description="case", continuous_update=True,
                                  layout={"width": "480px"}, style={"description_width": "40px"}),
    }
    fig = app_figure(figsize)
    ax = fig.add_subplot()
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.13, top=0.9)
    state = {"drawn": None, "ring": None, "note": None}
    parameters = [p for p in ["bird", *_parameters(frame)] if p in frame.columns]

    def draw_axes(app, chosen):
        ax.clear()
        sweep.plot(frame, chosen[0], chosen[1], hue=None if chosen[2] == NO_HUE else chosen[2], ax=ax)
        values = frame[chosen[0]]
        if _wide(values):
            ax.set_xscale("log")  # w_v = 1, 10, 100: evenly spaced by their ratios
        legend = ax.get_legend()
        if legend is not None:
            legend.set_loc("best")
        enlarge_small_texts(fig)
        (ring,) = ax.plot([], [], "o", ms=14, mfc="none", mec="crimson", mew=2.2, zorder=5)
        note = ax.text(0.01, 0.02, "", transform=ax.transAxes, fontsize=11, color="crimson", zorder=5)
        state.update(drawn=chosen, ring=ring, note=note)
        app.set_moving([ring, note])
        app.invalidate()

    def update(app):
        c = app.controls
        chosen = (c["x"].value, c["y"].value, c["hue"].value)
        if chosen[0] == chosen[1]:
            raise ParameterError("y", chosen[1], "a column other than x")
        if state["drawn"] != chosen:
            draw_axes(app, chosen)
        row = frame.iloc[c["case"].value]
        value = row[chosen[1]]
        ok = row["status"] == "ok" and value is not None and numpy.isfinite(float(value))
        if ok:
            state["ring"].set_data([_position(frame, chosen[0], row[chosen[0]])], [float(value)])
            state["note"].set_text("")
        else:
            state["ring"].set_data([], [])
            state["note"].set_text(f"case {c['case'].value}: {row['status']}, no {chosen[1]}")
        said = ", ".join(f"{p} = {_text(row[p])}" for p in parameters)
        numbers = [f"{name} {_text(row[name])}" for name in dict.fromkeys([chosen[1], "cruise_wingbeat_frequency_hz", "cruise_mechanical_power_w",
                                                                           "max_deviation_m", "final_speed_error_m_per_s", "mean_E"]) if name in frame.columns]
        error = f"; {html.escape(str(row['error_type']))}: {html.escape(str(row['error_message']))}" if row["status"] != "ok" else ""
        app.readout.value = (f"<b>case {c['case'].value}</b> of {len(frame)} (key {html.escape(str(row['case']))}): {html.escape(said)}; "
                             f"{html.escape(str(row['status']))}{error}<br>{html.escape(', '.join(numbers))}")

    app = make_app(fig, controls, update, rows=[widgets.HBox([controls["x"], controls["y"], controls["hue"]]), controls["case"]], draw=False)
    app.refresh()
    return app
