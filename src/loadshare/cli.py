"""The ``loadshare`` command line.

Exit codes: 0 ok, 2 bad input (one line on stderr naming the field, the value and what is allowed),
1 anything else that went wrong. Every command that reports figures takes ``--json``: then stdout
carries exactly one JSON object and everything human-readable goes to stderr.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from typing import Any

from loadshare.errors import LoadshareError


def _json_default(o: object) -> object:
    if hasattr(o, "tolist"):
        return o.tolist()
    return str(o)


def _clean(obj: Any) -> Any:
    """JSON has no NaN/Inf: write them as null (the field then reads 'not available')."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    return obj


def _emit(figures: dict[str, Any], as_json: bool, human: str) -> None:
    if as_json:
        print(human, file=sys.stderr)
        print(json.dumps(_clean(figures), default=_json_default))
    else:
        print(human)


def _cmd_example(args: argparse.Namespace) -> int:
    from loadshare.example import frontal_pull_example

    res = frontal_pull_example(pull_n=args.pull)
    human = (
        f"frontal pull on synthetic inputs ({args.pull:.1f} N for {res.duration_s:.1f} s):\n"
        f"  travelled {res.distance_m:.3f} m, final base speed {res.final_base_speed_mps:.4f} m/s,\n"
        f"  clearance base footprint to box {res.final_clearance_m:.3f} m,\n"
        f"  F_ext x {res.final_f_ext_x_n:.2f} N balanced by F_obs x {res.final_f_obs_x_n:.2f} N,\n"
        f"  statuses seen: {', '.join(res.statuses)}"
    )
    _emit(res.as_dict(), args.json, human)
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from loadshare.bench import run_benchmarks

    names = args.only.split(",") if args.only else None
    figures = run_benchmarks(names, progress=lambda n: print(f"bench: {n} ...", file=sys.stderr))
    lines = [
        f"  {k:28s} {v:10.3f}" if isinstance(v, float) else f"  {k:28s} {v}"
        for k, v in figures.items()
        if k != "not_measured"
    ]
    human = "loadshare bench (medians/p99 of one run on this machine):\n" + "\n".join(lines)
    if figures["not_measured"]:
        human += "\n  not measured yet: " + ", ".join(figures["not_measured"])
    _emit(figures, args.json, human)
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = argparse.ArgumentParser(prog="loadshare", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser(
        "example", help="drive the controller at a box on synthetic inputs (no simulator)"
    )
    p.add_argument(
        "--pull",
        type=float,
        default=6.0,
        help="pull force along x [N] (default 6, as the frontal scenario)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=_cmd_example)

    p = sub.add_parser("demo", help="the main job: see README")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--pull", type=float, default=6.0, help=argparse.SUPPRESS)
    p.set_defaults(func=_cmd_example)

    p = sub.add_parser("bench", help="print the benchmark figures (never fails on timing)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--only", default="", help="comma-separated benchmark names")
    p.set_defaults(func=_cmd_bench)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``loadshare`` console script."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except LoadshareError as exc:
        print(f"loadshare: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("loadshare: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
