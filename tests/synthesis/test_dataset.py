"""Sharded grasp datasets (issue 14): Ray with 2 local workers gives the one-worker dataset; a job killed half-way
resumes to the same result; the CLI's --best scene is a scene file the loader and analyze take."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import handdyn as hd
from handdyn import cli
from handdyn import synthesis as sy

SRC = str(Path(hd.__file__).resolve().parents[1])


def _same(a: sy.GraspSet, b: sy.GraspSet) -> None:
    assert len(a) == len(b)
    for f in ("g_po", "theta", "g_oc", "quality", "seed"):
        assert np.array_equal(getattr(a, f), getattr(b, f)), f


@pytest.fixture(scope="module")
def hand() -> sy.SynthesisHand:
    return sy.allegro()


@pytest.fixture(scope="module")
def one_worker(hand: sy.SynthesisHand, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("one") / "ds"
    res = sy.synthesize_dataset(hand, hd.shapes.Sphere(0.04), 24, out, shard_size=6, seed=5, progress=False,
                                epsilon=False)
    assert res.shards_run == 4 and res.shards_resumed == 0 and res.ray_start == 0.0
    return out


def test_manifest_and_resume_without_redoing(hand: sy.SynthesisHand, one_worker: Path) -> None:
    man = json.loads((one_worker / "manifest.json").read_text())
    assert man["hand"] == "allegro_right" and man["object"] == {"shape": "sphere", "radius": 0.04}
    assert [e["seed"] for e in man["shards"]] == sy.shard_seeds(5, 4)
    assert man["versions"]["ray"] and man["versions"]["numpy"]
    stamp = [(one_worker / e["file"]).stat().st_mtime_ns for e in man["shards"]]
    again = sy.synthesize_dataset(hand, hd.shapes.Sphere(0.04), 24, one_worker, shard_size=6, seed=5,
                                  progress=False, epsilon=False)
    assert again.shards_run == 0 and again.shards_resumed == 4
    assert stamp == [(one_worker / e["file"]).stat().st_mtime_ns for e in man["shards"]]
    with pytest.raises(hd.InputError, match="another job's dataset"):
        sy.synthesize_dataset(hand, hd.shapes.Sphere(0.04), 24, one_worker, shard_size=6, seed=6, progress=False,
                              epsilon=False)


@pytest.mark.slow  # a local Ray starts (~10-30 s on 2 loaded cores)
def test_two_ray_workers_give_the_one_worker_dataset(hand: sy.SynthesisHand, one_worker: Path,
                                                     tmp_path: Path) -> None:
    res = sy.synthesize_dataset(hand, hd.shapes.Sphere(0.04), 24, tmp_path / "two", shard_size=6, seed=5,
                                workers=2, progress=False, epsilon=False)
    assert res.shards_run == 4 and res.ray_start > 0 and res.worker_start > 0
    assert 0 < res.work < res.seconds  # the synthesis proper, Ray's and the actors' start-up excluded
    _same(sy.read_dataset(one_worker), sy.read_dataset(tmp_path / "two"))


@pytest.mark.slow  # three CLI runs of 8 shards, one in a subprocess
def test_a_killed_job_resumes_to_the_same_result(tmp_path: Path) -> None:
    args = [sys.executable, "-m", "handdyn", "synthesize", "allegro-sphere", "--n", "40", "--shard-size", "5",
            "--seed", "2", "--no-epsilon", "--quiet"]
    env = {**os.environ, "PYTHONPATH": SRC, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    out = tmp_path / "killed"
    proc = subprocess.Popen([*args, "--out", str(out)], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 240
        while not (out / "shard-00001.parquet").exists() and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait()
    done = sorted(p.name for p in out.glob("shard-*.parquet"))
    assert 2 <= len(done) < 8, done  # killed half-way: some shards written, not all
    assert cli.main([*args[3:], "--out", str(out)]) == 0
    assert cli.main([*args[3:], "--out", str(tmp_path / "clean")]) == 0
    _same(sy.read_dataset(out), sy.read_dataset(tmp_path / "clean"))
    assert not list(out.glob("*.tmp"))


def test_best_grasp_as_a_scene_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "best"
    assert cli.main(["synthesize", "allegro-sphere", "--n", "8", "--out", str(out), "--best", "--quiet",
                     "--no-epsilon"]) == 0
    scene = hd.load_scene(out / "best.toml")
    gs = sy.read_dataset(out).best(1)
    assert scene.kind == "grasp"
    assert np.allclose(scene.g_po0, gs.g_po[0], atol=1e-9)  # the pose through xyz/rpy and back
    r = hd.force_closure(scene.contacts)
    assert r.is_force_closure and abs(r.quality - gs.quality[0]) < 1e-7
    assert np.allclose(scene.theta0, gs.theta[0], atol=1e-6)  # the loader's IK starts at the synthesized posture
    cli.main(["analyze", str(out / "best.toml")])
    assert "force closure          yes" in capsys.readouterr().out
    # ... and simulate and report take it: a short run on the plant the scene chose (MuJoCo for a redundant point
    # grasp), whose run folder NumPy reads without handdyn, and its HTML report.
    run = tmp_path / "run"
    code = cli.main(["simulate", str(out / "best.toml"), "--duration", "0.02", "--out", str(run), "--quiet"])
    summary = json.loads((run / "summary.json").read_text())
    assert code == 0 and not summary["dropped"] and "failed" not in summary["events"], (code, summary)
    assert summary["rms_position_error"] < 1e-3  # held still to < 1 mm over the 20 ms
    with np.load(run / "series.npz") as series:
        assert series["theta"].shape[1] == 16 and np.isfinite(series["theta"]).all()
    assert cli.main(["report", str(run), "-o", str(tmp_path / "best.html")]) == 0
    assert (tmp_path / "best.html").stat().st_size > 100_000


def test_cli_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["synthesize", "allegro-sphere", "--n", "0", "--out", str(tmp_path / "x")]) == 2
    assert "n: expected a number of candidate grasps >= 1" in capsys.readouterr().err
    assert cli.main(["synthesize", "allegro-sphere", "--n", "4", "--mu", "0", "--out", str(tmp_path / "y")]) == 2
    assert "mu: expected a friction coefficient > 0" in capsys.readouterr().err
