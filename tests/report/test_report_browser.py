"""The report in a real browser: Debian's chromium, headless, driven by playwright, the file opened from a file://
URL with the network off. No console errors, the 3D canvas is drawn, the plots are there, and play advances the
animation (the slider, the time and the plots' cursor move). Screenshots go to ``$HANDDYN_SCREENSHOTS`` (default
``reports/screenshots`` in the checkout).

Under CI (``CI=true``) a missing browser or playwright is a failure, not a skip: ``make test`` installs chromium
(the Makefile's ``browser`` target) and playwright (requirements.txt)."""

from __future__ import annotations

import io
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import handdyn as hd
from handdyn import report

pytestmark = [pytest.mark.browser, pytest.mark.slow]

CHROMIUM = os.environ.get("HANDDYN_CHROMIUM", "/usr/bin/chromium")
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
SHOTS = Path(os.environ.get("HANDDYN_SCREENSHOTS", Path(__file__).resolve().parents[2] / "reports" / "screenshots"))
# Loading plotly.js (4.8 MB) takes ~0.5 s on an idle core; on a shared, loaded 2-core machine we measured 40-80 s.
LOAD_MS = 300_000


def _missing(what: str) -> None:
    msg = f"{what} (as root: apt-get install -y chromium; pip install -r requirements.txt)"
    if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
        pytest.fail(f"CI: {msg}")
    pytest.skip(msg)


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _missing("playwright is not installed")
    if not (os.path.isfile(CHROMIUM) and os.access(CHROMIUM, os.X_OK)):
        _missing(f"no browser at {CHROMIUM}")
    profile = tempfile.mkdtemp(prefix="handdyn-chromium-")
    with sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(profile, executable_path=CHROMIUM, args=ARGS, headless=True,
                                                   viewport={"width": 1600, "height": 1000}, offline=True)
        yield ctx
        ctx.close()
    shutil.rmtree(profile, ignore_errors=True)


def _open(browser: Any, path: Path) -> tuple[Any, list[str]]:
    page = browser.new_page()
    errors: list[str] = []
    page.on("console", lambda m: errors.append(f"console {m.type}: {m.text}") if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(f"page error: {e}"))
    page.on("requestfailed", lambda r: errors.append(f"request failed: {r.url}"))
    page.goto(path.resolve().as_uri(), wait_until="commit", timeout=LOAD_MS)
    page.wait_for_function("window.handdyn !== undefined", timeout=LOAD_MS, polling=500)
    page.evaluate("window.handdyn.ready")
    page.wait_for_timeout(500)
    return page, errors


def _drawn_fraction(png: bytes) -> tuple[float, int]:
    """Share of pixels that differ from the background colour, and the number of distinct colours."""
    from PIL import Image

    a = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).reshape(-1, 3).astype(int)
    colours, counts = np.unique(a, axis=0, return_counts=True)
    background = colours[np.argmax(counts)]
    return float(np.mean(np.abs(a - background).sum(1) > 30)), len(colours)


@pytest.fixture(scope="module")
def report_page(browser: Any, long_run_dir: Path) -> Iterator[tuple[Any, list[str]]]:
    out = report.write_report(long_run_dir)
    page, errors = _open(browser, out)
    yield page, errors
    page.close()


def test_opens_without_errors_and_draws(report_page: tuple[Any, list[str]]) -> None:
    page, errors = report_page
    SHOTS.mkdir(parents=True, exist_ok=True)
    page.evaluate("window.handdyn.setFrame(Math.floor(window.handdyn.frames * 0.6))")
    page.wait_for_timeout(1500)
    page.screenshot(path=str(SHOTS / "report_full.png"), full_page=True)
    png = page.locator("#hd-scene").screenshot(path=str(SHOTS / "report_3d.png"))
    drawn, colours = _drawn_fraction(png)
    assert drawn > 0.05 and colours > 50, (drawn, colours)  # a blank canvas: ~0 and a handful of colours
    assert page.locator("#hd-scene canvas").count() >= 1
    traces = page.locator("#hd-plots .scatterlayer .trace").count()
    assert traces >= 20, traces  # errors, forces and limits, margins, slip, drift, energy, 9 torques
    titles = page.evaluate("[...document.querySelectorAll('#hd-plots .annotation-text')].map(e => e.textContent)")
    for t in ("position error (mm)", "contact force (N)", "slip (mm)", "energy (J)", "joint torque (N·m)"):
        assert t in titles, titles
    assert not errors, errors


def test_play_advances_the_animation(report_page: tuple[Any, list[str]]) -> None:
    page, errors = report_page
    page.evaluate("window.handdyn.setFrame(0)")
    page.wait_for_timeout(300)
    before = (page.locator("#hd-slider").input_value(), page.locator("#hd-time").inner_text(),
              page.evaluate("document.getElementById('hd-cursor').style.left"),
              page.evaluate("document.getElementById('hd-scene').data[0].x[0]"))
    page.locator("#hd-play").click()
    page.wait_for_function("window.handdyn.frame() >= 5", timeout=LOAD_MS, polling=200)
    # pause with the button; on a loaded machine playback (time-based) may already have reached the last frame and
    # stopped by itself, and a click then would start it again
    if page.evaluate("window.handdyn.playing()"):
        page.locator("#hd-play").click()
        page.wait_for_function("!window.handdyn.playing()", timeout=LOAD_MS, polling=100)
    page.wait_for_timeout(500)
    after = (page.locator("#hd-slider").input_value(), page.locator("#hd-time").inner_text(),
             page.evaluate("document.getElementById('hd-cursor').style.left"),
             page.evaluate("document.getElementById('hd-scene').data[0].x[0]"))
    assert int(after[0]) > int(before[0]) and after[1] != before[1], (before, after)
    assert float(after[2].rstrip("px")) > float(before[2].rstrip("px"))  # the plots' cursor moved right
    assert after[3] != before[3]  # the box moved
    assert not page.evaluate("window.handdyn.playing()")
    # the slider drives the same cursor
    page.locator("#hd-slider").fill(str(page.evaluate("window.handdyn.frames") - 1))
    page.wait_for_timeout(500)
    assert page.evaluate("window.handdyn.time()") == pytest.approx(report.read_run(
        Path(page.url.removeprefix("file://")).parent).series["t"][-1])
    page.screenshot(path=str(SHOTS / "report_end.png"))
    assert not errors, errors


def test_static_grasp_page(browser: Any, tmp_path: Path) -> None:
    scene = hd.systems.trifinger_box_scene()
    hand = scene.hand
    frame = report.grasp_frame(hand, scene.theta0, scene.g_po0)
    geom = report.geometry_from_hand(hand, {"shape": "box", "size": [0.06, 0.08, 0.06]}, 0.01)
    f = hd.optimal_contact_forces(hand.contacts, -np.concatenate([hand.body.mass * hand.gravity, np.zeros(3)]))
    path = report.write_grasp_html(tmp_path / "grasp.html", geom, frame, f=f, title="TriFinger cube: static grasp",
                                   tables=[{"title": "Grasp", "rows": [["force closure", "yes"]]}])
    page, errors = _open(browser, path)
    SHOTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(SHOTS / "grasp_static.png"))
    drawn, _ = _drawn_fraction(page.locator("#hd-scene").screenshot())
    assert drawn > 0.05
    assert not page.locator("#hd-controls").is_visible() and not page.locator("#hd-right").is_visible()
    assert not errors, errors
    page.close()


def test_planar_run_report(browser: Any, tmp_path: Path) -> None:
    """A planar scene (the two-finger box, SE(2) poses lifted to 3D in the run folder): the report opens without
    errors, the view is drawn and play moves the box in its plane (z stays 0: nothing leaves the plane)."""
    from handdyn.scene import load_scene, simulate_scene

    run = simulate_scene(load_scene("planar-two-finger-box"), duration=0.3, out=tmp_path / "planar")
    assert run.geometry["planar"] and not run.failed
    page, errors = _open(browser, report.write_report(tmp_path / "planar"))
    SHOTS.mkdir(parents=True, exist_ok=True)
    drawn, colours = _drawn_fraction(page.locator("#hd-scene").screenshot(path=str(SHOTS / "report_planar.png")))
    assert drawn > 0.05 and colours > 50, (drawn, colours)
    obj = "document.getElementById('hd-scene').data[0]"
    before = page.evaluate(f"[{obj}.x.slice(), {obj}.y.slice(), {obj}.z.slice()]")
    page.evaluate("window.handdyn.setFrame(window.handdyn.frames - 1)")
    page.wait_for_timeout(500)
    after = page.evaluate(f"[{obj}.x.slice(), {obj}.y.slice(), {obj}.z.slice()]")
    moved = np.abs(np.array(after[:2]) - np.array(before[:2])).max()
    assert moved > 1e-4, moved  # the trajectory moves the box (m)
    # the box's vertices are ±half its thickness about the plane z = 0 at every frame: no out-of-plane motion
    np.testing.assert_allclose(np.abs(after[2]), np.abs(before[2]), atol=1e-6)  # same numbers: only x, y move
    assert not errors, errors
    page.close()


def test_cylinder_object(browser: Any, tmp_path: Path) -> None:
    """A cylinder object in the 3D view (the static grasp page): drawn as a 32-sided prism, 66 vertices (32 on each
    rim and the two cap centres), with its axis along the object frame's z."""
    scene = hd.systems.trifinger_box_scene()
    hand = scene.hand
    frame = report.grasp_frame(hand, scene.theta0, scene.g_po0)
    r, h = 0.03, 0.08
    geom = report.geometry_from_hand(hand, {"shape": "cylinder", "radius": r, "height": h}, 0.01)
    path = report.write_grasp_html(tmp_path / "cylinder.html", geom, frame, title="a cylinder")
    page, errors = _open(browser, path)
    SHOTS.mkdir(parents=True, exist_ok=True)
    drawn, _ = _drawn_fraction(page.locator("#hd-scene").screenshot(path=str(SHOTS / "grasp_cylinder.png")))
    assert drawn > 0.05
    obj = "document.getElementById('hd-scene').data[0]"
    assert page.evaluate(f"{obj}.type") == "mesh3d"
    pts = np.array(page.evaluate(f"[{obj}.x, {obj}.y, {obj}.z]")).T  # in the palm frame
    assert pts.shape == (66, 3)
    g = np.asarray(scene.g_po0)
    local = (pts - g[:3, 3]) @ g[:3, :3]  # back to the object frame
    rim = local[:64]
    tol = 2e-4  # the page rounds positions to 1e-4 m
    np.testing.assert_allclose(np.hypot(rim[:, 0], rim[:, 1]), r, atol=tol)
    np.testing.assert_allclose(np.abs(local[:, 2]), np.r_[np.full(64, h / 2), h / 2, h / 2], atol=tol)
    assert not errors, errors
    page.close()


def test_soft_finger_torsion_is_drawn(browser: Any, tmp_path: Path) -> None:
    """Soft-finger contacts (the Allegro hand on a sphere): each nonzero torsion τ is an arc about its contact
    normal, in the contact's tangent plane at the drawn radius, turning the right-hand way of τ; zero torsion draws
    nothing."""
    from handdyn.scene import load_scene

    scene = load_scene("allegro-sphere")
    hand = scene.hand
    assert all(c.model == "soft" for c in hand.contacts)
    frame = report.grasp_frame(hand, scene.theta0, scene.g_po0)
    geom = report.geometry_from_hand(hand, scene.obj.geometry(), 0.012)
    f = np.zeros(hand.m)
    f[2::4] = 1.0  # 1 N along each normal
    tau = np.array([0.004, -0.002] + [0.0] * (hand.k - 2))
    f[3::4] = tau
    page, errors = _open(browser, report.write_grasp_html(tmp_path / "soft.html", geom, frame, f=f, title="soft"))
    SHOTS.mkdir(parents=True, exist_ok=True)
    page.locator("#hd-scene").screenshot(path=str(SHOTS / "grasp_torsion.png"))
    trace = page.evaluate("document.getElementById('hd-scene').data"
                          ".findIndex(t => (t.name || '').includes('torsion'))")
    assert trace >= 0
    xyz = page.evaluate("(i) => { const t = document.getElementById('hd-scene').data[i]; return [t.x, t.y, t.z]; }",
                        trace)
    pts = np.array([[np.nan if v is None else v for v in c] for c in xyz], dtype=float).T
    runs = np.split(pts, np.flatnonzero(np.isnan(pts[:, 0])))
    arcs = [r[~np.isnan(r[:, 0])] for r in runs]
    arcs = [a for a in arcs if len(a) > 3]  # the arcs (25 points), not the barbs (3)
    assert len(arcs) == 2, [len(a) for a in arcs]  # two contacts carry torsion
    g_pc = np.asarray(frame["g_pc"])
    for arc, i in zip(arcs, (0, 1)):
        p, n = g_pc[i, :3, 3], g_pc[i, :3, 2]
        d = arc - p
        r = np.linalg.norm(d, axis=1)
        np.testing.assert_allclose(r, r[0], atol=2e-4)  # a circle about the contact point (page rounding 1e-4 m)
        np.testing.assert_allclose(d @ n, 0.0, atol=2e-4)  # in the tangent plane
        turn = np.cross(d[0], d[len(d) // 4]) @ n  # the sense of the first quarter of the arc about n
        assert np.sign(turn) == np.sign(tau[i]), (i, turn)
    assert not errors, errors
    page.close()
