"""The viewer page in a real headless Chromium (Debian's chromium and chromium-driver)."""

import shutil
import time

import pytest

import motionsynth
from motionsynth import MotionsynthError
from motionsynth.cli.main import main
from motionsynth.viz.viewer import write_viewer
from tests.helpers import recording

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
DRIVER = shutil.which("chromedriver")


@pytest.fixture
def page(tmp_path):
    motions = [recording("walk").with_positions(recording("walk").positions[:240]), recording("throw")]
    motionsynth.save(motions, tmp_path / "m.npz")
    assert main(["view", str(tmp_path / "m.npz"), "--out", str(tmp_path / "view.html")]) == 0
    return tmp_path / "view.html"


def test_page_is_self_contained(page):
    html = page.read_text()
    assert "http://" not in html and "https://" not in html and "<script src" not in html
    assert '"labels":"action=walk, affect=neutral"' in html


def test_bad_output_name(tmp_path):
    with pytest.raises(MotionsynthError, match="must end in .html"):
        write_viewer([recording()], tmp_path / "view.txt")


def _browser():
    if not (CHROMIUM and DRIVER):
        pytest.skip("Debian's chromium and chromium-driver are not installed (.ci/run installs them where it can)")
    webdriver = pytest.importorskip("selenium.webdriver", reason="selenium (dev extra) drives the browser")
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync", "--window-size=1000,700"):  # fmt: skip
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(service=Service(DRIVER), options=options)


def _no_errors(driver):
    errors = [entry for entry in driver.get_log("browser") if entry["level"] == "SEVERE"]
    assert not errors, errors


def test_page_plays_in_headless_chromium(page):
    driver = _browser()
    try:
        driver.get(page.as_uri())
        picture = "return document.getElementById('view').toDataURL();"
        inked = """const c = document.getElementById('view'), d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
                   let n = 0; for (let i = 0; i < d.length; i += 4) if (d[i] < 200) n++; return n;"""  # fmt: skip
        assert driver.execute_script(inked) > 200, "the canvas is blank"
        before = driver.execute_script(picture)
        driver.find_element("id", "play").click()
        time.sleep(0.8)
        assert driver.find_element("id", "play").text == "Pause"
        assert driver.execute_script(picture) != before, "pressing play did not change the picture"
        _no_errors(driver)
    finally:
        driver.quit()


def test_a_timeline_take_shows_its_segments_on_the_time_slider(tmp_path):
    walk = recording("walk")
    segments = [
        {"action": "walk", "affect": None, "start_frame": 0, "end_frame": 120, "start_s": 0.0, "end_s": 2.0},
        {"action": "knock", "affect": "sad", "start_frame": 120, "end_frame": 240, "start_s": 2.0, "end_s": 4.0},
    ]
    take = walk.with_positions(walk.positions[:240], metadata={"timeline": segments})
    write_viewer([take], tmp_path / "take.html")
    driver = _browser()
    try:
        driver.get((tmp_path / "take.html").as_uri())
        marks = driver.find_elements("css selector", "#marks .mark")
        assert [m.text for m in marks] == ["walk", "knock@sad"]
        slider = driver.find_element("id", "scrub")
        offset = marks[1].location["x"] - slider.location["x"]
        assert abs(offset / slider.size["width"] - 0.5) < 0.03  # the boundary at 2 s of 4 s
        at = "return segmentAt(DATA.motions[0], arguments[0]);"
        assert [driver.execute_script(at, t) for t in (0.5, 2.5, 4.0)] == ["walk", "knock@sad", "knock@sad"]
        _no_errors(driver)
    finally:
        driver.quit()
