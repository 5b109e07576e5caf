"""The ``handdyn`` command line: a thin layer over the public API.

``handdyn demo`` runs the built-in examples (``make demo``); ``handdyn demo --section NAME`` runs one of them.
``handdyn report RUN_DIR [-o FILE]`` writes the HTML report of a run folder.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from . import demos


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


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="handdyn",
        description="Hand dynamics and control (Murray, Li and Sastry, ch. 6): models, analyses, simulations.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("demo", help="run the built-in examples")
    p.add_argument("--section", default="all", choices=("all", *demos.SECTIONS), help="run one section only")
    p.set_defaults(func=_demo)
    p = sub.add_parser("report", help="write the HTML report of a run folder (plots and a 3D animation)",
                       description="Write one self-contained HTML file (plotly.js inlined, opens offline) with the "
                                   "run's plots (tracking, contact forces against their cone limits, slip, drift, "
                                   "energy, torques) and a 3D animation of the hand and the object.")
    p.add_argument("run_dir", metavar="RUN_DIR", help="a run folder written by 'handdyn simulate'")
    p.add_argument("-o", "--output", metavar="FILE", default=None, help="the HTML file (default RUN_DIR/report.html)")
    p.set_defaults(func=_report)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
