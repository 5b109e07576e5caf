"""Every command on every built-in scene (short durations), checked by content against the library's own numbers;
run folders read back with NumPy and json alone."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

import handdyn as hd
from handdyn import cli
from handdyn.scene import analyze, builtin_scenes, derive, load_scene, simulate_scene

ROOT = Path(__file__).resolve().parents[2]
BUILTIN = sorted(builtin_scenes())
SYSTEMS = ("pendulum", "four-bar", "rolling-disk")


def test_schema_and_scenes_and_new(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    assert cli.main(["schema"]) == 0
    schema = json.loads(capsys.readouterr().out)
    assert schema["title"] == "handdyn scene" and "contacts" in schema["properties"]
    assert "(kg)" in json.dumps(schema)  # units are stated
    assert cli.main(["scenes"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [ln.split()[0] for ln in lines] == BUILTIN  # one line each, the name first
    out = tmp_path / "mine.toml"
    assert cli.main(["new", "trifinger-cube", "-o", str(out)]) == 0
    assert out.read_text() == builtin_scenes()["trifinger-cube"].read_text()
    assert cli.main(["new", "trifinger-cube", "-o", str(out)]) == 2  # no silent overwrite
    assert load_scene(out).name == "trifinger-cube"


def test_analyze_json_of_three_soft_fingers_equals_the_library(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["analyze", "three-soft-fingers-box", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    g = hd.systems.three_soft_finger_grasp()
    fc = hd.force_closure(g.contacts)
    a = out["grasp"]
    assert a["G"]["rank"] == np.linalg.matrix_rank(hd.grasp_map(g.contacts)) == 6
    assert a["force_closure"]["is_force_closure"] is True
    assert a["force_closure"]["quality"] == pytest.approx(fc.quality, rel=1e-12)
    assert a["force_closure"]["reason"] == fc.reason
    np.testing.assert_allclose(a["force_closure"]["internal_force"], fc.internal_force, atol=1e-12)
    assert a["ferrari_canny"] == pytest.approx(hd.ferrari_canny(g.contacts), rel=1e-12)
    f = hd.optimal_contact_forces(g.contacts, -g.gravity_wrench())
    np.testing.assert_allclose(a["min_contact_forces"]["f"], f, atol=1e-9)  # the cone solver's own tolerance
    assert a["internal_forces_dim"] == hd.internal_force_basis(hd.grasp_map(g.contacts)).shape[1]
    assert out["findings"] == []


@pytest.mark.parametrize("name", BUILTIN)
def test_analyze_every_builtin(name: str, capsys: pytest.CaptureFixture[str]) -> None:
    code = cli.main(["analyze", name])
    text = capsys.readouterr().out
    assert text.startswith(name) and "Findings" in text
    result = analyze(load_scene(name))
    json.dumps(result, allow_nan=False)  # strict JSON
    if name == "scara-box":  # MLS 6.3: redundant and not manipulable: findings, exit code 4
        assert code == 4 and result["hand"]["redundant"] and not result["hand"]["manipulable"]
        assert {f["kind"] for f in result["findings"]} == {"not_manipulable", "degenerate"}
        assert result["hand"]["K_h_dim"] == 2 and result["hand"]["H_dim"] == 5
    else:
        assert code == 0, result["findings"]
    if name == "allegro-sphere":
        s = load_scene(name)
        M_t = hd.object_dynamics(s.hand, s.theta0, s.g_po0, np.zeros(6))[0]
        np.testing.assert_allclose(result["hand"]["M_tilde_eigenvalues"], np.linalg.eigvalsh(M_t), rtol=1e-10)
        assert result["hand"]["J_h"]["shape"] == [16, 16]


def test_infeasible_analysis_is_a_finding(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """One soft finger on the side of a box neither closes the grasp nor holds the box against gravity."""
    import tomli_w

    raw = tomllib.loads(builtin_scenes()["three-soft-fingers-box"].read_text())
    raw["contacts"] = raw["contacts"][:1]
    p = tmp_path / "one-finger.toml"
    p.write_text(tomli_w.dumps(raw))
    assert cli.main(["analyze", str(p), "--json"]) == 4
    out = json.loads(capsys.readouterr().out)
    assert {f["kind"] for f in out["findings"]} == {"not_force_closure", "infeasible"}
    assert out["grasp"]["min_contact_forces"] is None
    text = builtin_scenes()["three-soft-fingers-box"].read_text().replace("mu = 0.6", "mu = 0.0")
    p.write_text(text)
    assert cli.main(["analyze", str(p)]) == 3  # a soft contact without friction is no contact the library has
    err = capsys.readouterr().err
    assert "contacts[0].mu: expected a valid contact, got mu: expected a friction coefficient" in err


def test_bad_scene_exits_3_with_one_line(tmp_path: Path) -> None:
    p = tmp_path / "bad.toml"
    p.write_text(builtin_scenes()["trifinger-cube"].read_text().replace("mass = 0.1", "mass = -0.1"))
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    r = subprocess.run([sys.executable, "-m", "handdyn", "analyze", str(p)], capture_output=True, text=True,
                       env=env, cwd=ROOT)
    assert r.returncode == 3
    assert r.stderr.strip().splitlines() == [f"handdyn analyze: {p}: object.mass: expected greater than 0, got -0.1"]


@pytest.mark.parametrize("name", SYSTEMS)
def test_derive(name: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["derive", name, "--latex"]) == 0
    tex = capsys.readouterr().out
    assert "\\begin{align}" in tex and "M(q)" in tex and "A(q)" in tex
    src = derive(name, "python")
    ns: dict[str, object] = {}
    exec(compile(src, f"<derive {name}>", "exec"), ns)
    s = load_scene(name)
    M = ns["mass"](s.q0)  # type: ignore[operator]
    A = ns["constraint"](s.q0)  # type: ignore[operator]
    np.testing.assert_allclose(M, s.system.mass(s.q0), rtol=1e-12, atol=1e-12)  # SymPy vs the numeric system
    np.testing.assert_allclose(np.abs(A @ s.dq0).max(), 0.0, atol=1e-9)
    if name == "pendulum":  # the tension m g + m v²/l = 10.81 N at the bottom (MLS Example 6.1)
        assert "holonomic" in tex
        np.testing.assert_allclose(ns["multipliers"](s.q0, s.dq0), [10.81], rtol=1e-12)  # type: ignore[operator]


def _read(run_dir: Path) -> tuple[dict, dict[str, np.ndarray], list, dict, dict, dict]:
    """A run folder with NumPy, json and tomllib alone."""
    with np.load(run_dir / "series.npz") as z:
        series = {k: z[k] for k in z.files}
    meta = json.loads((run_dir / "meta.json").read_text())
    return (tomllib.loads((run_dir / "scene.toml").read_text()), series,
            json.loads((run_dir / "events.json").read_text()), json.loads((run_dir / "summary.json").read_text()),
            meta, json.loads((run_dir / "geometry.json").read_text()))


@pytest.mark.parametrize("name", [n for n in BUILTIN if n != "three-soft-fingers-box"])
def test_simulate_every_builtin(name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / name
    code = cli.main(["simulate", name, "--plant", "handdyn", "--duration", "0.05", "--out", str(out), "--quiet"])
    assert f"run folder: {out}" in capsys.readouterr().out
    scene, series, events, summary, meta, geometry = _read(out)
    assert scene["name"] == name and meta["complete"] is True and meta["plant"] == "handdyn"
    T = len(series["t"])
    assert all(len(v) == T for v in series.values())
    if name == "scara-box":  # J_h is singular: the grasp controller cannot run, and says so
        assert code == 4 and events and events[0]["kind"] in ("singular", "failed")
        return
    assert code == 0 and T in (50, 51)
    assert summary["ticks"] == T
    if "hand" in scene and "object" in scene:
        k = len(geometry["mu"])
        assert series["g_po"].shape == (T, 4, 4) and series["g_pc"].shape == (T, k, 4, 4)
        assert series["link_origins"].shape[:2] == (T, k) and series["tips"].shape == (T, k, 3)
        np.testing.assert_allclose(series["tips"], series["link_origins"][:, :, -1])


def test_cli_simulate_without_contacts_is_a_scene_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["simulate", "three-soft-fingers-box", "--quiet"]) == 3
    assert "expected a hand to simulate" in capsys.readouterr().err


def test_tracking_error_equals_the_librarys_own_loop(tmp_path: Path) -> None:
    """The run folder's pos_err is that of the loop of docs/tutorial_control.md (GraspController + step_grasp)."""
    scene = load_scene("trifinger-ball")
    simulate_scene(scene, duration=0.2, out=tmp_path / "run")
    _, series, *_ = _read(tmp_path / "run")
    c = scene.spec.controller
    hand = scene.hand
    ctrl = hd.GraspController(hand, c.Kp, c.Kv, margin=c.margin, squeeze=c.squeeze)
    th, g, V, dt = scene.theta0.copy(), scene.g_po0.copy(), np.zeros(6), 1e-3
    dth = hd.hand_state_from_object(hand, th, g, V)
    g1 = g.copy()
    g1[:3, 3] += [0.0, 0.01, 0.01]
    errors = []
    for k in range(200):
        g_d, V_d, dV_d = hd.se3_decoupled_trajectory(k * dt, 1.5, scene.g_po0, g1)
        errors.append(np.linalg.norm(g[:3, 3] - g_d[:3, 3]))
        tau = ctrl.torques(th, dth, g, V, g_d, V_d, dV_d, check=False)
        th, dth, g, V, _ = hd.step_grasp(hand, th, dth, g, V, tau, dt)
    np.testing.assert_allclose(series["pos_err"], errors, rtol=1e-9, atol=1e-15)  # the same arithmetic
    assert series["pos_err"].max() > 1e-7  # and not trivially zero


def test_ctrl_c_leaves_a_valid_partial_run(tmp_path: Path) -> None:
    scene = load_scene("pendulum")

    def interrupt(t: float) -> None:
        if 0.25 <= t < 0.45:  # once: after the third chunk of 0.1 s
            os.kill(os.getpid(), signal.SIGINT)

    run = simulate_scene(scene, duration=2.0, out=tmp_path / "run", progress=interrupt)
    _, series, events, summary, meta, _ = _read(tmp_path / "run")
    assert meta["complete"] is False and events[-1]["kind"] == "interrupted"
    assert 0.2 < series["t"][-1] < 1.0 and summary["ticks"] == len(series["t"]) and not run.complete


@pytest.mark.slow
def test_trifinger_cube_on_mujoco(tmp_path: Path) -> None:
    """``handdyn simulate trifinger-cube --plant mujoco``: the run folder has MuJoCo's forces, slip and the library
    runner's tracking errors (run_grasp on the same plant and controller)."""
    out = tmp_path / "cube"
    assert cli.main(["simulate", "trifinger-cube", "--plant", "mujoco", "--duration", "0.3", "--out", str(out),
                     "--quiet"]) == 0
    _, series, _events, summary, meta, geometry = _read(out)
    assert meta["plant"] == "mujoco" and geometry["object"] == {"shape": "box", "size": [0.06, 0.08, 0.06]}
    assert np.isfinite(series["f_mujoco"]).all() and series["slip"].shape[1] == 3
    from handdyn.scene._library import mujoco_scene

    ref = mujoco_scene("trifinger_box_scene")()
    ctrl = ref.controller(Kp=400.0, Kv=40.0, margin=0.3)
    traj = hd.object_trajectory(ref.g_po0, 2.0, [0.0, 0.02, 0.02], np.radians(15), np.ones(3) / np.sqrt(3))
    run = hd.run_grasp(ref.plant, ctrl, traj, 0.3, tips=ref.tips, settle=0.3)
    # the same plant, controller and trajectory up to the rounding of the file's numbers (bases to 1e-17 m,
    # the rotation vector to 1e-11 rad): MuJoCo's contact solver amplifies that, but not beyond 1 µm
    np.testing.assert_allclose(series["pos_err"], run.position_error, atol=1e-6)
    assert summary["rms_position_error"] == pytest.approx(run.rms_position, rel=1e-2, abs=1e-7)


def test_analyze_html_draws_the_grasp(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``analyze --html`` writes one self-contained page (plotly inlined, no network) that draws the grasp at its
    posture with the minimum contact forces the analysis found, and the verdicts."""
    out = tmp_path / "grasp.html"
    assert cli.main(["analyze", "trifinger-cube", "--html", str(out)]) == 0
    text = out.read_text(encoding="utf-8")
    assert "Plotly" in text and "force closure" in text and "Ferrari" in text
    from html.parser import HTMLParser

    class Sources(HTMLParser):  # script contents are CDATA: only real tags are seen
        def __init__(self) -> None:
            super().__init__()
            self.found: list[str] = []

        def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
            self.found += [v or "" for k, v in attrs if k in ("src", "href") and tag in ("script", "link", "img")]

    parser = Sources()
    parser.feed(text)
    assert [u for u in parser.found if not u.startswith("data:")] == []  # nothing loaded from elsewhere
    f = analyze(load_scene("trifinger-cube"))["grasp"]["min_contact_forces"]["f"]
    assert len(f) == 9 and max(abs(x) for x in f) > 0.2  # the forces drawn hold the 100 g cube (0.98 N)
