"""``workbench view``'s flight.html in Chromium: opened from disk, it loads the flight, plays it, pauses, and asks no server for anything.

The shipped eagle cruise's page is opened as a ``file://`` URL with every
request routed: ``file:``, ``data:`` and ``blob:`` ones go through, any other
is recorded and aborted (there must be none). Once model-viewer reports the
model loaded, two pictures of the playing flight a fraction of a wingbeat
apart must show the bird (its brown feathers and body, near the middle) in
different poses; after Pause two pictures half a second apart must be the
same, and the time slider moves the paused bird to the time it shows. WebGL runs on Chromium's SwiftShader with the suite's own flags
(conftest.py: headless, ``--disable-gpu``); nothing more is needed. The
pictures go to ``ci-artifacts/screenshots/flight-viewer-*.png``.
"""

from __future__ import annotations

import io
import time

import numpy as np
import pytest

import lab_driver as ui
from servers import REPO, SCREENSHOTS
from workbench import viewer

CRUISE = REPO / "lessons" / "data" / "flights" / "eagle-cruise"
LOCAL_SCHEMES = ("file:", "data:", "blob:")
#: Playback time (s of the flight) between the two pictures of the playing bird: a quarter of the cruise's ~0.3 s beat.
PLAYED_BETWEEN_PICTURES_S = 0.075

_STATE_JS = """() => {
  const v = document.getElementById('viewer');
  return {state: document.body.dataset.viewer, status: document.getElementById('status').textContent, loaded: v.loaded,
          paused: v.paused, time: v.currentTime, duration: v.duration, animations: v.availableAnimations,
          readout: document.getElementById('readout').textContent, button: document.getElementById('play').textContent};
}"""


@pytest.fixture(scope="module")
def flight_page(tmp_path_factory):
    return viewer.write_viewer(CRUISE, tmp_path_factory.mktemp("viewer") / "flight.html")


def _picture(page, name: str) -> tuple[np.ndarray, float, float]:
    """A screenshot of the page saved as ``flight-viewer-<name>.png``; the model-viewer element's part of it as an RGB array
    (the controls left out), and the animation's clock just before and after it (s)."""
    from PIL import Image

    before = page.evaluate(_STATE_JS)["time"]
    png = page.screenshot(path=SCREENSHOTS / f"flight-viewer-{name}.png")
    after = page.evaluate(_STATE_JS)["time"]
    box = page.locator("#viewer").bounding_box()
    left, top = round(box["x"]), round(box["y"])
    picture = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    return picture[top : top + round(box["height"]), left : left + round(box["width"])], before, after


def _bird_mask(picture: np.ndarray) -> np.ndarray:
    """The bird's pixels: its brown and tan feathers, body and bones (red well above blue); the sky is bluish grey, the paths' lines grey."""
    return picture[..., 0] - picture[..., 2] > 25


def _wait_for_playback_time(page, after: float, timeout_s: float = 30.0) -> float:
    """Wait until the animation's clock has run ``after`` s of flight past now (it loops: measured with its wrap-around)."""
    state = page.evaluate(_STATE_JS)
    start, duration = state["time"], state["duration"]
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        now = page.evaluate(_STATE_JS)["time"]
        if (now - start) % duration >= after:
            return now
        page.wait_for_timeout(20)
    pytest.fail(f"the animation's clock did not advance {after} s in {timeout_s} s (from {start:.3f} s)")


def test_the_page_plays_the_flight_offline_and_pause_stops_it(page, flight_page):
    blocked, seen = [], []

    def route(request_route):
        url = request_route.request.url
        if url.startswith(LOCAL_SCHEMES):
            request_route.continue_()
        else:
            blocked.append(url)
            request_route.abort()

    page.context.route("**/*", route)
    page.on("request", lambda request: seen.append(request.url[:120]))
    with ui.screenshot_on_failure(page, "flight-viewer"):
        page.goto(flight_page.as_uri())
        page.wait_for_function("document.body.dataset.viewer !== 'loading'", timeout=120_000)
        state = page.evaluate(_STATE_JS)
        assert state["state"] == "loaded" and state["loaded"], f"model-viewer did not load the flight: {state['status']}{ui.console_note(page)}"
        assert state["animations"] == ["flight"] and state["duration"] == pytest.approx(1.144, abs=1e-3)
        assert page.title() == "eagle: eagle-cruise, 1.14 s"

        _wait_for_playback_time(page, 0.01)  # autoplay: the clock runs
        page.select_option("#speed", "0.05")  # slow motion: a screenshot (about a second here) spans a small part of a beat
        start, wall = page.evaluate(_STATE_JS)["time"], time.monotonic()
        page.wait_for_timeout(1000)
        speed = ((page.evaluate(_STATE_JS)["time"] - start) % 1.144) / (time.monotonic() - wall)
        first, *first_times = _picture(page, "playing-1")
        _wait_for_playback_time(page, PLAYED_BETWEEN_PICTURES_S)
        second, *second_times = _picture(page, "playing-2")

        page.click("#play")
        page.wait_for_function("document.getElementById('viewer').paused")
        page.wait_for_timeout(300)  # a frame or two after the pause
        paused = page.evaluate(_STATE_JS)
        third, *_ = _picture(page, "paused")
        page.wait_for_timeout(500)
        still = page.evaluate(_STATE_JS)
        fourth, *_ = _picture(page, "paused-later")

        page.fill("#time", "0.5")  # the slider, while paused (at the speed 0.05)
        page.wait_for_timeout(300)
        scrubbed = page.evaluate(_STATE_JS)
        fifth, *_ = _picture(page, "scrubbed")

        console_errors = list(page.console_errors)
        # The harness itself: a request to a server is seen and stopped.
        page.evaluate("fetch('https://cdn.example.invalid/probe.js').catch(() => null)")
        page.wait_for_timeout(200)

    a, b = _bird_mask(first), _bird_mask(second)
    height, width = a.shape
    times = lambda t: f"{t[0]:.3f}-{t[1]:.3f} s"  # noqa: E731
    print(
        f"flight viewer: at 0.05x the clock ran {speed:.3f} s per s; pictures at t = {times(first_times)} and {times(second_times)}: "
        f"bird {a.sum()} and {b.sum()} px of {a.size}, {(a ^ b).sum()} px changed; paused at t = {paused['time']:.3f} s; requests {seen}"
    )
    assert blocked == ["https://cdn.example.invalid/probe.js"], f"the page asked the network for {blocked[:-1]}"
    assert [url for url in seen if not url.startswith(LOCAL_SCHEMES)] == blocked, seen
    assert 0 < speed < 0.1, f"the clock ran {speed:.3f} s per s at the speed 0.05"
    for mask in (a, b):
        assert mask.sum() > 0.01 * mask.size, "the bird is missing or tiny"
        rows, columns = np.nonzero(mask)
        assert abs(rows.mean() / height - 0.5) < 0.2 and abs(columns.mean() / width - 0.5) < 0.2, "the bird is not near the middle"
    assert (a ^ b).sum() > 0.15 * (a | b).sum(), "the bird's picture did not change while the flight played"

    assert paused["paused"] and paused["button"] == "Play"
    assert still["time"] == paused["time"] and still["readout"] == paused["readout"], "the clock ran on after Pause"
    assert np.array_equal(third, fourth), "the picture changed after Pause"
    assert scrubbed["paused"] and scrubbed["time"] == pytest.approx(0.5, abs=1e-3) and scrubbed["readout"] == "t = 0.500 s of 1.144 s"
    assert not np.array_equal(fourth, fifth), "the slider did not move the bird"
    assert not console_errors, console_errors
