"""Checks shared by the widget apps' tests (issue 14's layout rules)."""


def assert_slider_tracks(controls, count=None):
    """Each slider among ``controls`` keeps a draggable track: its width minus its label box and chrome is >= MIN_SLIDER_TRACK_PX (issue 14)."""
    from workbench.viz.apps import MIN_SLIDER_TRACK_PX
    from workbench.viz.wingbeat import SLIDER_CHROME_PX

    sliders = [c for c in controls if hasattr(c, "readout_format")]
    if count is not None:
        assert len(sliders) == count, f"{len(sliders)} sliders, expected {count}"
    for control in sliders:
        width, label = (int(v.removesuffix("px")) for v in (control.layout.width, control.style.description_width))
        assert width - label - SLIDER_CHROME_PX >= MIN_SLIDER_TRACK_PX, (control.description, width, label)
