"""Grasp datasets: :func:`synthesize_dataset` splits n candidates into shards, synthesizes them in-process (one
worker) or on long-lived Ray actors (a local Ray for several workers, or an existing cluster at an address), each of
which loads handdyn once and takes many shards, and writes one
Parquet file per shard and a manifest (hand, object, seeds, versions).

Shard *i* is ``synthesize_grasps(hand, shape, n_i, seed=s_i)`` with ``s_i`` drawn from
``numpy.random.SeedSequence([seed, i])``: the dataset is a function of (hand, object, options, n, shard size, seed)
only, whatever the number of workers and whatever order the shards finish in. A shard's file is written under a
temporary name and renamed when complete, so an interrupted job is resumed by running it again: finished shards
are kept, the others are redone.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from time import perf_counter
from typing import Any

import numpy as np

from .._validation import as_int, as_output_path, as_path, check_instance
from ..errors import InputError
from ..shapes import Shape
from ._graspset import GraspSet, read_parquet
from ._hands import SynthesisHand
from ._synthesize import _check_args, _geometry, synthesize_grasps

__all__ = ["DatasetResult", "read_dataset", "shard_seeds", "synthesize_dataset"]

FORMAT = "handdyn-grasp-dataset/1"


@dataclass(frozen=True)
class DatasetResult:
    """What :func:`synthesize_dataset` did: the folder, the shards run now and those found done, the grasps kept,
    and the seconds: ``ray_start`` starting (or joining) Ray, ``worker_start`` until every worker had imported
    handdyn, loaded its compiled kernels and run a warm-up, ``seconds`` the whole call. The synthesis proper took
    ``seconds - ray_start - worker_start`` (:attr:`work`)."""

    path: Path
    shards_run: int
    shards_resumed: int
    grasps: int
    ray_start: float
    seconds: float
    worker_start: float = 0.0

    @property
    def work(self) -> float:
        """Seconds of synthesis, Ray's and the workers' start-up excluded."""
        return self.seconds - self.ray_start - self.worker_start


def shard_seeds(seed: int, count: int) -> list[int]:
    """The seed of every shard, from ``SeedSequence([seed, i])``."""
    seed, count = as_int(seed, "seed", minimum=0), as_int(count, "count", minimum=1)
    return [int(np.random.SeedSequence([seed, i]).generate_state(1, dtype=np.uint32)[0]) for i in range(count)]


def _versions() -> dict[str, str]:
    out = {}
    for dist in ("handdyn", "numpy", "numba", "ray", "mujoco", "pyarrow", "trimesh"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = ""
    return out


def _shard(hand: SynthesisHand, shape: Any, n: int, seed: int, options: dict[str, Any]) -> GraspSet:
    return synthesize_grasps(hand, shape, n, seed=seed, batch=n, **options)


def _plan(hand: SynthesisHand, shape: Any, n: int, shard_size: int, seed: int,
          options: dict[str, Any]) -> dict[str, Any]:
    counts = [min(shard_size, n - s) for s in range(0, n, shard_size)]
    seeds = shard_seeds(seed, len(counts))
    return {
        "format": FORMAT,
        "hand": hand.name,
        "joints": [jn for c in hand.chains for jn in c.joint_names],
        "tip_radius": hand.tip_radius.tolist(),
        "object": _geometry(shape),
        "n": n,
        "shard_size": shard_size,
        "seed": seed,
        "options": options,
        "shards": [{"index": i, "n": c, "seed": s, "file": f"shard-{i:05d}.parquet"}
                   for i, (c, s) in enumerate(zip(counts, seeds))],
    }


def _check_manifest(path: Path, plan: dict[str, Any]) -> None:
    if not path.is_file():
        return
    old = json.loads(path.read_text())
    keys = ("format", "hand", "joints", "tip_radius", "object", "n", "shard_size", "seed", "options")
    diff = [k for k in keys if old.get(k) != plan[k]]
    if diff:
        raise InputError(f"out: {path.parent} holds another job's dataset (its manifest differs in {diff}); "
                         "choose another folder or delete it")


def _write(out: Path, entry: dict[str, Any], gs: GraspSet) -> None:
    tmp = out / (entry["file"] + ".tmp")
    gs.to_parquet(tmp)
    os.replace(tmp, out / entry["file"])


class _Worker:
    """A long-lived Ray actor: imports handdyn, loads the compiled kernels and builds the object's surface proxy
    once (a warm-up shard of 8 candidates), then takes shard after shard."""

    def __init__(self, hand: SynthesisHand, shape: Any, options: dict[str, Any]) -> None:
        self.hand, self.shape, self.options = hand, shape, options
        _shard(hand, shape, 8, 0, options)

    def ready(self) -> bool:
        return True

    def run(self, n: int, seed: int) -> GraspSet:
        return _shard(self.hand, self.shape, n, seed, self.options)


def _ray_actors(hand: SynthesisHand, shape: Any, todo: list[dict[str, Any]], options: dict[str, Any],
                workers: int, address: str | None, out: Path, bar: Any) -> tuple[float, float]:
    """Run the shards on ``workers`` Ray actors, each kept busy with two shards in flight; returns the seconds
    Ray took to start and the seconds until every actor was warm."""
    import ray

    t0 = perf_counter()
    src = str(Path(__file__).resolve().parents[2])  # the folder holding the handdyn package
    env = {"env_vars": {"PYTHONPATH": os.pathsep.join([src, os.environ.get("PYTHONPATH", "")]),
                        "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}}
    started = not ray.is_initialized()
    if started:
        if address is None:
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False, runtime_env=env)
        else:
            ray.init(address=address, log_to_driver=False, runtime_env=env)
    ray_start = perf_counter() - t0
    try:
        t1 = perf_counter()
        cls = ray.remote(num_cpus=1)(_Worker)
        h, s = ray.put(hand), ray.put(shape)
        actors = [cls.remote(h, s, options) for _ in range(min(workers, len(todo)))]  # type: ignore[attr-defined]
        ray.get([a.ready.remote() for a in actors])  # type: ignore[attr-defined]
        worker_start = perf_counter() - t1
        queue = list(todo)
        pending: dict[Any, tuple[Any, dict[str, Any]]] = {}

        def submit(actor: Any) -> None:
            if queue:
                e = queue.pop(0)
                pending[actor.run.remote(e["n"], e["seed"])] = (actor, e)

        for a in actors:
            submit(a)
            submit(a)
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                actor, entry = pending.pop(ref)
                _write(out, entry, ray.get(ref))
                bar.update(1)
                submit(actor)
    finally:
        if started:
            ray.shutdown()
    return ray_start, worker_start


def synthesize_dataset(
    hand: SynthesisHand,
    shape: Any,
    n: int,
    out: str | Path,
    *,
    shard_size: int = 128,
    seed: int = 0,
    workers: int = 1,
    address: str | None = None,
    progress: bool = True,
    **options: Any,
) -> DatasetResult:
    """Synthesize a grasp dataset of ``n`` candidates into the folder ``out`` (see the module docstring).

    Parameters
    ----------
    hand : SynthesisHand
    shape : handdyn.shapes shape
    n : int
        Candidates in all (each shard holds the grasps kept from ``shard_size`` of them).
    out : path
        The dataset folder: ``manifest.json`` and ``shard-00000.parquet``, ...
    shard_size, seed : int
    workers : int
        1: in-process, no Ray; more: a local Ray with that many CPUs.
    address : str, optional
        An existing Ray cluster (``ray://host:10001`` or ``auto``); ``workers`` is then ignored.
    progress : bool
        A tqdm progress bar on stderr.
    **options
        Passed to :func:`synthesize_grasps` (``mu``, ``contact_model``, ``tolerance``, ...); JSON-able values.

    Returns
    -------
    DatasetResult
    """
    check_instance(hand, SynthesisHand, "hand")
    check_instance(shape, Shape, "shape")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n <= 0:
        raise InputError(f"n: expected a number of candidate grasps >= 1, got {n!r}")
    seed = as_int(seed, "seed", minimum=0)
    folder = as_output_path(out, "out", directory=True)
    if isinstance(shard_size, bool) or not isinstance(shard_size, (int, np.integer)) or shard_size <= 0:
        raise InputError(f"shard_size: expected an integer >= 1, got {shard_size!r}")
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers <= 0:
        raise InputError(f"workers: expected an integer >= 1, got {workers!r}")
    try:
        json.dumps(options)
    except TypeError:
        raise InputError(f"options: expected JSON-able values (numbers, strings), got {options!r}") from None
    _check_args(1, options.get("contact_model", "point"), options.get("mu", 0.5), options.get("gamma"),
                options.get("tolerance", 1e-3))
    from tqdm import tqdm

    folder.mkdir(parents=True, exist_ok=True)
    plan = _plan(hand, shape, int(n), int(shard_size), int(seed), options)
    man = folder / "manifest.json"
    _check_manifest(man, plan)
    man.write_text(json.dumps({**plan, "versions": _versions()}, indent=1) + "\n")
    todo = [e for e in plan["shards"] if not (folder / e["file"]).is_file()]
    t0 = perf_counter()
    ray_start = worker_start = 0.0
    with tqdm(total=len(plan["shards"]), initial=len(plan["shards"]) - len(todo), unit="shard",
              disable=not progress, desc="synthesize") as bar:
        if todo and workers == 1 and address is None:
            for e in todo:
                _write(folder, e, _shard(hand, shape, e["n"], e["seed"], options))
                bar.update(1)
        elif todo:
            ray_start, worker_start = _ray_actors(hand, shape, todo, options, int(workers), address, folder, bar)
    grasps = sum(len(read_parquet(folder / e["file"])) for e in plan["shards"])
    return DatasetResult(folder, len(todo), len(plan["shards"]) - len(todo), grasps, ray_start,
                         perf_counter() - t0, worker_start)


def read_dataset(path: str | Path) -> GraspSet:
    """Every grasp of a dataset folder, shards in order, as one GraspSet."""
    folder = as_path(path, "path", exists=True, kind="dataset folder")
    man = folder / "manifest.json"
    if not man.is_file():
        raise InputError(f"path: {folder} is not a grasp dataset (no manifest.json)")
    plan = json.loads(man.read_text())
    missing = [e["file"] for e in plan["shards"] if not (folder / e["file"]).is_file()]
    if missing:
        raise InputError(f"path: the dataset {folder} is incomplete ({len(missing)} shards missing, e.g. "
                         f"{missing[0]}); run the job again to finish it")
    return GraspSet.concatenate([read_parquet(folder / e["file"]) for e in plan["shards"]])


def __dir__() -> list[str]:
    return list(__all__)
