"""The ``handdyn`` command line: a thin layer over the public API (every command is a function of a scene).

``handdyn demo`` runs the built-in examples; ``handdyn scenes``, ``new``, ``schema``, ``analyze``, ``simulate`` and
``derive`` work on scene files (:mod:`handdyn.scene`). Exit codes: 0 success, 1 a failed demo check, 2 bad
command-line arguments, 3 a bad scene file (one line on stderr naming the file and the field), 4 findings (an
infeasible or degenerate analysis, or a run that failed, dropped the object or left a friction cone).
``handdyn report RUN_DIR [-o FILE]`` writes the HTML report of a run folder.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shutil
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from . import demos

EXIT_SCENE = 3
EXIT_FINDINGS = 4


def _demo(args: argparse.Namespace) -> int:
    sections = demos.SECTIONS if args.section == "all" else (args.section,)
    ok = True
    for name in sections:
        mod = demos.load(name)
        print(f"\n=== {mod.TITLE} ===")
        ok = bool(mod.run(sys.stdout)) and ok
    print("\nall demo checks passed" if ok else "\nSOME DEMO CHECKS FAILED")
    return 0 if ok else 1


def _report(args: argparse.Namespace) -> int:
    from .errors import HanddynError
    from .report import write_report

    try:
        path = write_report(args.run_dir, args.output)
    except HanddynError as exc:
        print(f"handdyn report: {exc}", file=sys.stderr)
        return 2
    print(f"report written to {path.resolve()} (open it in a browser; it needs no network)")
    return 0


def _schema(args: argparse.Namespace) -> int:
    from .scene import schema

    text = json.dumps(schema(), indent=2, ensure_ascii=False)
    if args.output:
        Path(args.output).write_text(text + "\n", encoding="utf-8")
        print(f"wrote {args.output}")
    else:
        print(text)
    return 0


def _scenes(args: argparse.Namespace) -> int:
    import tomllib

    from .scene import builtin_scenes

    items = builtin_scenes()
    w = max(len(n) for n in items)
    for name, path in items.items():
        data = tomllib.loads(path.read_text(encoding="utf-8"))
        kind = "system" if "system" in data else ("grasp" if "hand" in data and "object" in data else
                                                  "finger" if "hand" in data else "contacts")
        print(f"{name:<{w}}  {kind:<8}  {data.get('description', '')}")
    return 0


def _new(args: argparse.Namespace) -> int:
    from .scene import builtin_scenes

    src = builtin_scenes().get(args.name)
    if src is None:
        print(f"handdyn new: no built-in scene {args.name!r}; `handdyn scenes` lists them", file=sys.stderr)
        return 2
    dst = Path(args.output or f"{args.name}.toml")
    if dst.exists() and not args.force:
        print(f"handdyn new: {dst} exists (use --force to overwrite)", file=sys.stderr)
        return 2
    shutil.copyfile(src, dst)
    print(f"wrote {dst} (edit it, then: handdyn analyze {dst})")
    return 0


def _analyze(args: argparse.Namespace) -> int:
    from . import _compiled
    from .scene import analyze, format_analysis, has_problems, load_scene

    # a few one-shot calls: the kernels as plain Python beat loading Numba and its cache (~1.5 s)
    with contextlib.nullcontext() if "HANDDYN_JIT" in os.environ else _compiled.interpreted():
        scene = load_scene(args.scene)
        result = analyze(scene)
        print(json.dumps(result, indent=1) if args.json else format_analysis(result))
        if args.html:
            from .scene import write_analysis_html

            path = write_analysis_html(scene, result, args.html)
            print(f"grasp drawn in {Path(path).resolve()} (open it in a browser; it needs no network)",
                  file=sys.stderr)
    return EXIT_FINDINGS if has_problems(result) else 0


def _progress(duration: float, enabled: bool) -> tuple[Callable[[float], None], Callable[[], None]]:
    """A tqdm bar over simulated seconds on stderr, updated at most 200 times."""
    if not enabled:
        return (lambda t: None), (lambda: None)
    from tqdm import tqdm

    bar = tqdm(total=round(duration, 6), unit="s", desc="simulating", file=sys.stderr,
               bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.2f}/{total:.2f} s simulated [{elapsed}<{remaining}]")
    state = {"shown": 0.0}
    quantum = duration / 200

    def tick(t: float) -> None:
        if t - state["shown"] >= quantum:
            bar.update(min(t, duration) - state["shown"])
            state["shown"] = min(t, duration)

    return tick, bar.close


def _simulate(args: argparse.Namespace) -> int:
    from .scene import load_scene, simulate_scene

    scene = load_scene(args.scene)
    duration = args.duration if args.duration is not None else scene.spec.simulation.duration
    out = Path(args.out or Path("runs") / scene.name)
    tick, close = _progress(duration, (not args.quiet and sys.stderr.isatty()) or args.progress)
    try:
        run = simulate_scene(scene, plant=args.plant, duration=args.duration, step=args.step, out=out,
                             progress=tick)
    finally:
        close()
    s = run.summary
    parts = [f"{k} {v:.4g}" for k, v in s.items() if isinstance(v, float) and k.startswith(("rms", "min", "max"))]
    print(f"{scene.name} on {run.meta['plant']}: {s['ticks']} ticks, {', '.join(parts)}")
    for e in run.events[:10]:
        print(f"  event at t = {e['t']:.3f} s: {e['kind']}: {e['message']}")
    if len(run.events) > 10:
        print(f"  ... and {len(run.events) - 10} more events (events.json)")
    print(f"run folder: {run.path}" + ("" if run.complete else " (incomplete: interrupted)"))
    return EXIT_FINDINGS if run.failed else 0


def _derive(args: argparse.Namespace) -> int:
    from .scene import derive

    print(derive(args.system, "python" if args.python else "latex"))
    return 0



def _synthesize(args: argparse.Namespace) -> int:
    from .errors import InputError
    from .scene import load_scene, synthesis_hand_and_shape, write_best_grasp_scene
    from .synthesis import read_dataset, synthesize_dataset

    scene = load_scene(args.scene)
    try:
        hand, shape, _ = synthesis_hand_and_shape(scene)
        options: dict[str, Any] = {"mu": args.mu, "contact_model": args.contact_model, "epsilon": not args.no_epsilon}
        if args.contact_model == "soft":
            options["gamma"] = args.gamma
        res = synthesize_dataset(hand, shape, args.n, args.out, shard_size=args.shard_size, seed=args.seed,
                                 workers=args.workers, address=args.address, progress=not args.quiet, **options)
    except InputError as exc:
        print(f"handdyn synthesize: {exc}", file=sys.stderr)
        return 2
    print(f"{res.grasps} force-closure grasps from {args.n} candidates in {res.path} ({res.shards_run} shards run, "
          f"{res.shards_resumed} found done; {res.seconds:.1f} s" +
          (f", Ray start {res.ray_start:.1f} s, workers' start-up {res.worker_start:.1f} s)" if res.ray_start
           else ")"))
    if args.best:
        gs = read_dataset(res.path)
        if len(gs) == 0:
            print("handdyn synthesize: no grasp found, no --best scene written", file=sys.stderr)
            return EXIT_FINDINGS
        path = write_best_grasp_scene(scene, gs, Path(res.path) / "best.toml")
        print(f"best grasp written to {path} (handdyn analyze {path})")
    return 0


def _add_synthesize(sub: Any) -> None:
    """The ``synthesize`` subcommand (grasp synthesis, issue 14)."""
    p = sub.add_parser("synthesize", help="synthesize force-closure grasps of a scene's hand and object",
                       description="Synthesize grasps of the scene's hand on its object (its contacts are ignored): "
                       "N candidates in shards, each judged by the exact force-closure program; writes Parquet "
                       "shards and manifest.json into DIR, resumes an interrupted job, and gives the same grasps "
                       "for a seed whatever the number of workers. One worker runs in-process; more start a local "
                       "Ray; --address runs on an existing Ray cluster.")
    p.add_argument("scene", metavar="SCENE", help="scene file or built-in scene name")
    p.add_argument("--n", type=int, required=True, metavar="N", help="candidate grasps in all")
    p.add_argument("--out", required=True, metavar="DIR", help="the dataset folder")
    p.add_argument("--workers", type=int, default=1, metavar="K", help="parallel workers (default 1: no Ray)")
    p.add_argument("--address", metavar="ADDR", help="an existing Ray cluster (e.g. ray://host:10001 or auto)")
    p.add_argument("--best", action="store_true", help="also write the best grasp as DIR/best.toml, a scene file")
    p.add_argument("--seed", type=int, default=0, help="the dataset's seed (default 0)")
    p.add_argument("--shard-size", type=int, default=128, metavar="M", help="candidates per shard (default 128)")
    p.add_argument("--mu", type=float, default=0.5, help="friction coefficient (default 0.5)")
    p.add_argument("--contact-model", choices=("point", "soft"), default="point", help="contact model")
    p.add_argument("--gamma", type=float, default=0.005, help="torsional friction of soft fingers (m)")
    p.add_argument("--no-epsilon", action="store_true", help="skip the Ferrari-Canny epsilon (faster)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_synthesize)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="handdyn",
        description="Hand dynamics and control (Murray, Li and Sastry, ch. 6): models, analyses, simulations. "
        "SCENE is a scene file (TOML) or the name of a built-in scene (handdyn scenes). Exit codes: 0 ok, "
        "2 bad arguments, 3 bad scene file, 4 findings (infeasible or degenerate analysis, failed run).",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("demo", help="run the built-in examples", description="Run the built-in examples.")
    p.add_argument("--section", default="all", choices=("all", *demos.SECTIONS), help="run one section only")
    p.set_defaults(func=_demo)
    p = sub.add_parser("scenes", help="list the built-in scenes", description="List the built-in scenes, one a "
                       "line: name, kind (grasp, contacts, finger, system), description.")
    p.set_defaults(func=_scenes)
    p = sub.add_parser("new", help="copy a built-in scene out for editing",
                       description="Copy a built-in scene file to FILE (default NAME.toml) for editing.")
    p.add_argument("name", metavar="NAME", help="a built-in scene (handdyn scenes)")
    p.add_argument("-o", "--output", metavar="FILE", help="where to write it (default: NAME.toml)")
    p.add_argument("--force", action="store_true", help="overwrite FILE if it exists")
    p.set_defaults(func=_new)
    p = sub.add_parser("schema", help="print the JSON Schema of scene files",
                       description="Print the JSON Schema of scene files (for editors); units are SI and stated.")
    p.add_argument("-o", "--output", metavar="FILE", help="write it to FILE instead of printing it")
    p.set_defaults(func=_schema)
    p = sub.add_parser("analyze", help="what the chapter computes about a scene's grasp",
                       description="Grasp map rank, force closure with quality and certificate, Ferrari-Canny "
                       "epsilon, internal forces, J_h and its null spaces, manipulability, the minimum contact forces "
                       "against gravity, M~ eigenvalues, tendon verdicts and tensions, a constrained system's "
                       "multipliers. Exits with 4 when something is infeasible or degenerate (see findings). The "
                       "compiled kernels run as plain Python here (the same arithmetic, no Numba start-up for a few "
                       "one-shot calls); HANDDYN_JIT=1 in the environment runs them compiled.")
    p.add_argument("scene", metavar="SCENE", help="scene file or built-in scene name")
    p.add_argument("--json", action="store_true", help="print the analysis as JSON (SI units) instead of text")
    p.add_argument("--html", metavar="FILE", help="also draw the grasp (3D view, minimum forces, cones) into FILE")
    p.set_defaults(func=_analyze)
    p = sub.add_parser("simulate", help="run a scene's controller and write a run folder",
                       description="Run the scene's controller on its plant with a progress bar and write a run "
                       "folder (scene.toml, meta.json, series.npz, events.json, summary.json, geometry.json). Ctrl-C "
                       "ends the run early and still writes the folder (meta.json: complete = false). Exits with 4 "
                       "if the run failed, dropped the object or violated a friction cone.")
    p.add_argument("scene", metavar="SCENE", help="scene file or built-in scene name")
    p.add_argument("--plant", choices=("handdyn", "mujoco"), help="handdyn: the exact constrained system; "
                   "mujoco: MuJoCo with real frictional contacts (default: the scene's simulation.plant)")
    p.add_argument("--duration", type=float, metavar="S", help="simulated seconds (default: the scene's)")
    p.add_argument("--step", type=float, metavar="S", help="time step in seconds (default: the scene's)")
    p.add_argument("--out", metavar="DIR", help="the run folder (default: runs/NAME)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--progress", action="store_true", help="show the progress bar even when stderr is no terminal")
    p.set_defaults(func=_simulate)
    p = sub.add_parser("derive", help="symbolic equations of a built-in constrained system",
                       description="The symbolic equations (SymPy) of a built-in constrained system: M, C, N, the "
                       "constraints A (and h), A-dot, the multipliers and reduced equations, as LaTeX or Python.")
    p.add_argument("system", metavar="SYSTEM", help="pendulum, four-bar or rolling-disk (as handdyn scenes names "
                   "them), or a scene file with a [system]")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--latex", action="store_true", help="LaTeX (the default)")
    g.add_argument("--python", action="store_true", help="generated Python source (NumPy functions)")
    p.set_defaults(func=_derive)
    p = sub.add_parser("report", help="write the HTML report of a run folder (plots and a 3D animation)",
                       description="Write one self-contained HTML file (plotly.js inlined, opens offline) with the "
                                   "run's plots (tracking, contact forces against their cone limits, slip, drift, "
                                   "energy, torques) and a 3D animation of the hand and the object.")
    p.add_argument("run_dir", metavar="RUN_DIR", help="a run folder written by 'handdyn simulate'")
    p.add_argument("-o", "--output", metavar="FILE", default=None, help="the HTML file (default RUN_DIR/report.html)")
    p.set_defaults(func=_report)
    _add_synthesize(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    from .scene import SceneError

    try:
        return int(args.func(args))
    except SceneError as exc:
        print(f"handdyn {args.command}: {exc}", file=sys.stderr)
        return EXIT_SCENE


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
