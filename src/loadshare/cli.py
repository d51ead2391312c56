"""The ``loadshare`` command line.

Exit codes: 0 ok, 2 bad input (one line on stderr naming the field, the value and what is allowed),
1 anything else that went wrong, 130 interrupted (Ctrl-C), 141 stdout closed by its reader
(``| head``). Every command that reports figures takes ``--json``: then stdout carries exactly one
JSON object and everything human-readable goes to stderr. Every subcommand takes ``-v``/``-q``/
``--log-level``; steps longer than a few seconds show progress on stderr (a bar on a terminal, one
line otherwise; ``-q`` silences it).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from loadshare import cli_support as cs
from loadshare.errors import LoadshareError
from loadshare.json_out import nonfinite_to_null
from loadshare.params import require_choice

log = logging.getLogger("loadshare.cli")


def _json_default(o: object) -> object:
    if hasattr(o, "tolist"):
        return o.tolist()
    return str(o)


def _emit(figures: dict[str, Any], as_json: bool, human: str) -> None:
    if as_json:
        print(human, file=sys.stderr)
        print(json.dumps(nonfinite_to_null(figures), default=_json_default))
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


def _load_params_arg(path: str | None):  # type: ignore[no-untyped-def]
    from loadshare.params import ControllerParams, load_params

    return load_params(path) if path else ControllerParams()


_QUIET = False  # set by -q: no progress lines
_SEED = cs.non_negative_int("--seed")
_PORT = cs.non_negative_int("--live-port")
PULL_MAX_N = 300.0  # [N] the Robotiq FT 300's force range
#: The names ``bench --only`` takes (:func:`loadshare.bench.available_benchmarks`, kept here so
#: that building the parser imports nothing heavy; a test checks they agree).
BENCHMARK_NAMES = ("control_step", "costmap_update", "safety_filter", "field", "simulator", "report", "ros2",
                   "ros", "campaign")


def _progress(label: str, total: float, unit: str, decimals: int = 0) -> cs.Progress:
    return cs.Progress(label, total, unit, quiet=_QUIET, decimals=decimals)


def _note_first_compile() -> None:
    if not _QUIET and cs.numba_cache_missing():
        print("loadshare: compiling the numba kernels (first run after set-up, about a minute; "
              "cached afterwards) ...", file=sys.stderr, flush=True)


def _params_file_model(path: str | None) -> str | None:
    """The ``obstacle.model`` a parameter file sets, if any."""
    if not path:
        return None
    import yaml

    try:
        data = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError):
        return None  # load_params has reported it already
    obstacle = data.get("obstacle") if isinstance(data, dict) else None
    model = obstacle.get("model") if isinstance(obstacle, dict) else None
    return str(model) if model is not None else None


def _run_one(scenario: str, params_path: str | None, seed: int, out: str | None,
             controller: str | None = None, live_port: int | None = None) -> tuple[dict[str, Any], Any]:
    """Run one scenario; ``controller`` (``--controller``) beats a model the scenario file pins.

    The metrics carry ``controller_source``: where the obstacle model came from (``--controller``,
    ``scenario file``, ``--params FILE`` or ``default``). With ``live_port`` the run is served live
    over the Foxglove WebSocket protocol on that port, paced to the wall clock.
    """
    from loadshare.compare import controller_params, without_model_override
    from loadshare.report.artefacts import remove_run_artefacts
    from loadshare.report.plots import write_plots
    from loadshare.sim.runner import run_scenario
    from loadshare.sim.scenario import load_scenario

    params = _load_params_arg(params_path)
    sc = load_scenario(scenario)
    unpinned = without_model_override(sc)
    if controller is not None:
        params = controller_params(controller, params)
        sc = unpinned
        source = "--controller"
    elif unpinned is not sc:
        source = f"scenario file {Path(sc.source).name}" if sc.source else "scenario file"
    elif _params_file_model(params_path) is not None:
        source = f"--params {params_path}"
    else:
        source = "default"
    out_dir = cs.check_output_folder("--out", out) if out else Path("runs") / sc.name
    removed = remove_run_artefacts(out_dir)
    if removed:
        log.info("removed the previous run's %s from %s", ", ".join(p.name for p in removed), out_dir)
    log.info("obstacle model %s (from %s)", sc.controller_params(params).obstacle.model, source)
    _note_first_compile()
    live = None
    if live_port is not None:
        from loadshare.report.live import LiveServer

        live = LiveServer(sc.controller_params(params).robot, port=live_port)
        print(f"live: {live.url} (Foxglove: Open connection; layout "
              "src/loadshare/report/foxglove_layout.json)", file=sys.stderr, flush=True)
    progress = _progress(sc.name, round(sc.duration_s, 1), "sim s", 1) \
        if sc.duration_s > 5.0 else None

    def on_progress(t_s: float, duration_s: float) -> None:
        log.debug("%s: t = %.1f of %.1f s", sc.name, t_s, duration_s)
        if progress is not None:
            progress(round(t_s, 1))

    try:
        result = run_scenario(sc, params, seed=seed, out_dir=out_dir, progress=on_progress,
                              metrics_extra={"controller_source": source},
                              on_step=live.on_step if live is not None else None)
    finally:
        if progress is not None:
            progress.close()
        if live is not None:
            live.close()
    write_plots(result, out_dir)
    return result.metrics, out_dir


def _metrics_text(metrics: dict[str, Any]) -> str:
    rows = []
    for k, v in metrics.items():
        rows.append(f"  {k:30s} {v:.4g}" if isinstance(v, float) else f"  {k:30s} {v}")
    return "\n".join(rows)


def _cmd_run(args: argparse.Namespace) -> int:
    metrics, out_dir = _run_one(args.scenario, args.params, args.seed, args.out, args.controller,
                                args.live_port if args.live else None)
    if args.animate:
        _animate(out_dir)
    if args.video:
        _render(out_dir)
    human = (f"{metrics['scenario']} (obstacle model {metrics['controller']}, from "
             f"{metrics['controller_source']}): outputs in {out_dir}/\n" + _metrics_text(metrics))
    _emit(metrics, args.json, human)
    return 0


def _animate(run_dir: str | Path) -> dict[str, Path]:
    from loadshare.report.animate import animate
    from loadshare.report.rundata import is_run_dir

    if not is_run_dir(Path(run_dir)):
        return animate(run_dir)  # raises the one-line error, before any progress line
    bar = _progress(f"animate {run_dir}", 0, "frames")
    try:
        return animate(run_dir, progress=bar)
    finally:
        bar.close()


def _render(run_dir: str | Path) -> Path:
    from loadshare.report.render3d import render
    from loadshare.report.rundata import is_run_dir

    if not is_run_dir(Path(run_dir)):
        return render(run_dir)  # raises the one-line error, before any progress line
    bar = _progress(f"render {run_dir}", 0, "frames")
    try:
        return render(run_dir, progress=bar)
    finally:
        bar.close()


def _cmd_demo(args: argparse.Namespace) -> int:
    metrics, out_dir = _run_one("cluttered", None, 0, args.out)
    human = ("loadshare demo: the thesis' cluttered-space experiment (§7.2.3) in MuJoCo\n"
             + _metrics_text(metrics)
             + f"\noutputs: {out_dir}/metrics.json, {out_dir}/recording.npz and the plots "
             + ", ".join(sorted(p.name for p in out_dir.glob("*.png"))))
    _emit(metrics, args.json, human)
    return 0


def _cmd_scenarios(args: argparse.Namespace) -> int:
    from loadshare.sim.scenario import list_scenarios

    scenarios = list_scenarios()
    width = max((len(name) for name in scenarios), default=0)
    human = "\n".join(f"  {name:{width}s}  {desc}" for name, desc in scenarios.items())
    _emit({"scenarios": scenarios}, args.json, human)
    return 0


def _cmd_params(args: argparse.Namespace) -> int:
    from loadshare.params_doc import (
        is_thesis_row,
        parameter_rows,
        parameters_markdown,
        parameters_text,
    )

    rows = parameter_rows(_load_params_arg(args.params))
    if args.thesis:
        rows = [r for r in rows if is_thesis_row(r)]
    if args.json:
        print(json.dumps({"parameters": nonfinite_to_null(rows)}, default=_json_default))
    elif args.markdown:
        print(parameters_markdown(rows))
    else:
        print(parameters_text(rows))
    return 0


def _cmd_ros_demo(args: argparse.Namespace) -> int:
    from loadshare.ros.demo import ros_demo

    if args.out:
        cs.check_output_folder("--out", args.out)
    metrics = ros_demo(args.scenario, json=args.json, out_dir=args.out, seed=args.seed)
    if args.json:
        print(json.dumps(nonfinite_to_null(metrics), default=_json_default))
    return 0


def _cmd_ros2_demo(args: argparse.Namespace) -> int:
    from loadshare.ros2.demo import ros2_demo

    metrics = ros2_demo(args.scenario, json=args.json, out_dir=args.out, seed=args.seed)
    if args.json:
        print(json.dumps(nonfinite_to_null(metrics), default=_json_default))
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from loadshare.campaign.seeds import parse_seeds
    from loadshare.compare import compact_table, compare
    from loadshare.variants import parse_variants

    variants = [v.name for v in parse_variants(args.controllers)]
    seeds = parse_seeds(args.seeds) if args.seeds else None
    out = str(cs.check_output_folder("--out", args.out or "runs/compare"))
    _note_first_compile()
    results = compare(args.scenarios or None, variants, out, seed=args.seed, seeds=seeds,
                      base_params=_load_params_arg(args.params), jobs=_campaign_jobs(args), ray=args.ray,
                      on_progress=_campaign_progress)
    human = (compact_table(results["results"])
             + f"\nkey metrics only; every metric in {out}/compare.md and {out}/compare.json")
    for f in results["failed_tasks"]:
        human += f"\nfailed: {f['key']} (seed {f['seed']}): {f['error']}; reproduce: {f['reproducer']}"
    _emit(results, args.json, human)
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from loadshare.campaign.seeds import parse_seeds
    from loadshare.errors import ParameterError
    from loadshare.sweep import (
        CSV_FILE,
        JSON_FILE,
        grid_points,
        parse_set,
        read_spec,
        spec_points,
        sweep,
    )

    spec = read_spec(args.spec) if args.spec else {}
    if args.set and spec:
        raise ParameterError("--set", args.set, "must not be combined with --spec (put the grid in the file)")
    points = grid_points(parse_set(args.set)) if args.set else spec_points(spec) if spec else []
    if not points:
        raise ParameterError("sweep", "nothing", "needs --set KEY=VALUES or --spec FILE")
    scenarios = args.scenarios or spec.get("scenarios") or []
    if not scenarios:
        raise ParameterError("scenarios", scenarios, "must name at least one scenario (arguments or spec scenarios:)")
    seeds_spec = args.seeds if args.seeds is not None else spec.get("seeds", "0")
    seeds = parse_seeds(",".join(map(str, seeds_spec)) if isinstance(seeds_spec, list) else str(seeds_spec))
    metrics = [m.strip() for m in args.metrics.split(",") if m.strip()]
    out = args.out
    doc = sweep(points, list(scenarios), seeds, controller=args.controller or spec.get("controller", "field"),
                base_params=_load_params_arg(args.params), out_dir=out, metrics=metrics, jobs=_campaign_jobs(args),
                ray=args.ray, on_progress=_campaign_progress)
    human = (f"loadshare sweep: {len(doc['points'])} points x {len(doc['scenarios'])} scenarios x "
             f"{len(doc['seeds'])} seeds = {len(doc['rows'])} runs ({doc['controller']})\n"
             f"outputs: {out}/{CSV_FILE}, {out}/{JSON_FILE} and a plot per parameter")
    for f in doc["failed_tasks"]:
        human += f"\nfailed: {f['key']} (seed {f['seed']}): {f['error']}; reproduce: {f['reproducer']}"
    _emit(doc, args.json, human)
    return 0


def _cmd_tune(args: argparse.Namespace) -> int:
    from loadshare.campaign.seeds import parse_seeds
    from loadshare.tune import Objective, TuneProblem, parse_param, tune

    objective = Objective(metric=args.objective, aggregate=args.aggregate, direction=args.direction,
                          require=tuple(r.strip() for r in args.require.split(",") if r.strip()))
    problem = TuneProblem(params=tuple(parse_param(p) for p in args.param), scenarios=tuple(args.scenarios),
                          seeds=tuple(parse_seeds(args.seeds)), controller=args.controller, objective=objective)
    doc = tune(problem, args.trials, args.out, storage=args.storage, study_name=args.study,
               sampler_seed=args.sampler_seed, base_params=_load_params_arg(args.params), jobs=_campaign_jobs(args),
               ray=args.ray, on_trial=lambda line: print(f"tune: {line}", file=sys.stderr))
    base, best = doc["baseline"], doc["best"]
    base_text = "-" if base is None else f"{base['value']:.6g}"
    best_text = "none" if best is None else f"{best['value']:.6g} with {best['params']}"
    out = args.out
    human = (f"loadshare tune: study {doc['study']} ({doc['storage']}), {len(doc['trials'])} trials; "
             f"{objective.aggregate} {objective.metric} ({objective.direction}; every run: "
             f"{', '.join(objective.require) or 'no requirement'})\n"
             f"  baseline (defaults): {base_text}\n  best feasible: {best_text}\n"
             f"outputs: {out}/best_params.yaml, {out}/tune.json, {out}/importance.png, {out}/history.png")
    _emit(doc, args.json, human)
    return 0


def _cmd_animate(args: argparse.Namespace) -> int:
    paths = _animate(args.dir)
    _emit({k: str(v) for k, v in paths.items()}, args.json, "wrote " + ", ".join(map(str, paths.values())))
    return 0


def _cmd_render(args: argparse.Namespace) -> int:
    path = _render(args.dir)
    _emit({"render": str(path)}, args.json, f"wrote {path}")
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from loadshare.report.html import report

    path = report(args.dir)
    _emit({"report": str(path)}, args.json, f"wrote {path}")
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    from loadshare.report.export import export

    path = export(args.dir, args.format, time_offset_s=args.start_time)
    _emit({"export": str(path)}, args.json, f"wrote {path}")
    return 0


def _campaign_jobs(args: argparse.Namespace) -> int:
    from loadshare.campaign import check_jobs, default_jobs

    return check_jobs(default_jobs() if args.jobs is None else args.jobs)


def _campaign_progress(p: Any) -> None:
    """Progress of a campaign on stderr: one line per finished, failed or lost task."""
    if not p.event.startswith("started"):
        print(p.line(), file=sys.stderr)


def _cmd_stress(args: argparse.Namespace) -> int:
    from pathlib import Path

    from loadshare.params import write_text_atomic
    from loadshare.stress import format_stress_table, run_stress

    out = Path(str(cs.check_output_folder("--out", args.out)))
    params = _load_params_arg(args.params)
    _note_first_compile()
    report = run_stress(args.episodes, args.seed, params=params, jobs=_campaign_jobs(args), ray=args.ray,
                        on_progress=_campaign_progress, checkpoint=out / "campaign.json")
    write_text_atomic(out / "stress.json", json.dumps(nonfinite_to_null(report), default=_json_default) + "\n")
    _emit(report, args.json, format_stress_table(report) + f"\noutputs: {out}/stress.json")
    return 0


def _cmd_sweep_passage(args: argparse.Namespace) -> int:
    from loadshare.sweep_passage import format_sweep_table, sweep_passage

    models = [m.strip() for m in args.models.split(",") if m.strip()]
    for m in models:
        require_choice("--models", m, ("thesis", "field"))
    layer_of = {"on": True, "off": False}
    layers = [layer_of[require_choice("--layers", v.strip(), tuple(layer_of))]
              for v in args.layers.split(",") if v.strip()]
    from loadshare.campaign.seeds import parse_seeds

    seeds = parse_seeds(args.seeds)
    report = sweep_passage(models, layers, seeds, args.min, args.max, args.step,
                           base=_load_params_arg(args.params),
                           progress=lambda what: print(f"sweep-passage: {what} ...", file=sys.stderr))
    _emit(report, args.json, format_sweep_table(report))
    return 0


def _cmd_fuzz(args: argparse.Namespace) -> int:
    from loadshare.fuzz import format_fuzz_report, run_fuzz

    if args.steps < 1:
        raise LoadshareError(f"--steps = {args.steps}: must be at least 1")
    report = run_fuzz(args.steps, args.seed, params=_load_params_arg(args.params))
    _emit(report.to_dict(), args.json, format_fuzz_report(report))
    return 0 if report.failures == 0 else 1


def _cmd_bench(args: argparse.Namespace) -> int:
    from loadshare.bench import available_benchmarks, run_benchmarks
    from loadshare.errors import ParameterError

    names = [n.strip() for n in args.only.split(",") if n.strip()] if args.only else None
    valid = list(available_benchmarks())
    for n in names or []:
        if n not in valid:
            raise ParameterError("--only", n, f"must be one of {', '.join(valid)}")
    figures = run_benchmarks(names, progress=lambda n: print(f"bench: {n} ...", file=sys.stderr))
    lines = [
        f"  {k:40s} {v:10.3f}" if isinstance(v, float) else f"  {k:40s} {v}"
        for k, v in figures.items()
        if k != "not_measured"
    ]
    human = "loadshare bench (medians/p99 of one run on this machine):\n" + "\n".join(lines)
    if figures["not_measured"]:
        human += "\n  not measured yet: " + ", ".join(figures["not_measured"])
    _emit(figures, args.json, human)
    return 0


def _cmd_compile_kernels(args: argparse.Namespace) -> int:
    from loadshare.kernel_cache import compile_kernels

    seconds = compile_kernels()
    human = "loadshare compile-kernels: the kernels' cache is full (wall time [s]):\n" + "\n".join(
        f"  {k:24s} {v:8.1f}" for k, v in seconds.items()
    )
    _emit(seconds, args.json, human)
    return 0


def _add_campaign_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--jobs", type=int, default=None,
                   help="worker processes on this machine (default: the number of cores; 1: serially)")
    p.add_argument("--ray", default=None, metavar="ADDRESS",
                   help="run on the Ray cluster at ADDRESS (or auto); needs loadshare[cluster]")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        ver = version("loadshare")
    except PackageNotFoundError:  # run from a source tree that was never installed
        ver = "unknown"
    parser = cs.OneLineParser(prog="loadshare", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"loadshare {ver}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser(
        "example", help="drive the controller at a box on synthetic inputs (no simulator)"
    )
    p.add_argument(
        "--pull",
        type=cs.finite_float("--pull", -PULL_MAX_N, PULL_MAX_N),
        default=6.0,
        help=f"pull force along x [N], within ±{PULL_MAX_N:g} (the FT 300's range; default 6, as frontal)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=_cmd_example)

    p = sub.add_parser("demo", help="the main job: simulate the thesis' cluttered experiment")
    p.add_argument("--out", default="runs/demo", help="output folder (default runs/demo)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=_cmd_demo)

    p = sub.add_parser("scenarios", help="list the built-in scenarios")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=_cmd_scenarios)

    p = sub.add_parser("params", help="list every parameter with its default, unit and bounds")
    p.add_argument("--params", default=None, help="controller parameter YAML file (its values)")
    p.add_argument("--thesis", action="store_true", help="only the parameters the thesis gives")
    p.add_argument("--markdown", action="store_true", help="a Markdown table (the README's)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=_cmd_params)

    p = sub.add_parser("run", help="simulate one scenario with the controller in the loop")
    p.add_argument("scenario", help="a built-in scenario name or a scenario YAML file")
    p.add_argument("--out", default=None, help="output folder (default runs/SCENARIO)")
    p.add_argument("--seed", type=_SEED, default=0, help="sensor noise seed, an integer >= 0 (default 0)")
    p.add_argument("--params", default=None, help="controller parameter YAML file")
    p.add_argument("--controller", choices=("thesis", "field"), default=None,
                   help="obstacle model (overrides the parameter file and a model the scenario file pins)")
    p.add_argument("--animate", action="store_true", help="also write topdown.mp4 and topdown.gif")
    p.add_argument("--video", action="store_true", help="also write the 3D render render.mp4")
    p.add_argument("--live", action="store_true",
                   help="serve the run live over the Foxglove WebSocket protocol, paced to the wall clock")
    p.add_argument("--live-port", type=_PORT, default=8765, help="port of --live (default 8765; 0: a free one)")
    p.add_argument("--json", action="store_true", help="print the metrics as one JSON object on stdout")
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("compare", help="run scenarios with each obstacle model side by side")
    p.add_argument("scenarios", nargs="*", help="scenario names or files (default: the comparison set)")
    p.add_argument("--controllers", default="thesis,field",
                   help="comma-separated variants MODEL[+MOD...]: MODEL thesis|field, MOD from "
                        "loadshare.variants.MODIFIERS (e.g. field+safety_on)")
    p.add_argument("--out", default=None, help="output folder (default runs/compare)")
    p.add_argument("--seed", type=_SEED, default=0, help="sensor noise seed shared by every run (>= 0)")
    p.add_argument("--seeds", default=None,
                   help="several seeds, e.g. 0-4 or 0,1,2: a row per seed and a summary (overrides --seed)")
    p.add_argument("--params", default=None, help="controller parameter YAML file")
    _add_campaign_args(p)
    p.add_argument("--json", action="store_true", help='print {"results": [...]} on stdout')
    p.set_defaults(func=_cmd_compare)

    for name, func, what in (("animate", _cmd_animate, "top-down MP4 and GIF of a run folder"),
                             ("render", _cmd_render, "3D MuJoCo follow-camera video of a run folder"),
                             ("report", _cmd_report, "self-contained HTML report of a run or compare folder")):
        p = sub.add_parser(name, help=what)
        p.add_argument("dir", help="a run folder (or, for report, a compare folder)")
        p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
        p.set_defaults(func=func)

    p = sub.add_parser("export", help="export a run's recording to MCAP or a ROS 1 bag")
    p.add_argument("dir", help="a run folder")
    p.add_argument("--format", choices=("mcap", "bag"), default="mcap", help="output format (default mcap)")
    p.add_argument("--start-time", type=cs.epoch_time("--start-time"), default=None,
                   help="epoch time of the run's t = 0: seconds since 1970 or ISO 8601 "
                        "(2026-12-20T16:00:00Z); default the run's wall-clock start")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=_cmd_export)

    p = sub.add_parser("stress", help="adversarial stress campaign: random worlds, humans and sensor faults")
    p.add_argument("--episodes", type=cs.positive_int("--episodes"), default=20,
                   help="number of episodes (default 20)")
    p.add_argument("--seed", type=_SEED, default=0, help="campaign seed, an integer >= 0 (default 0)")
    p.add_argument("--params", default=None, help="controller parameter YAML file")
    p.add_argument("--out", default="runs/stress",
                   help="folder for stress.json and the campaign checkpoint campaign.json (default runs/stress)")
    _add_campaign_args(p)
    p.add_argument("--json", action="store_true", help="print the report as one JSON object on stdout")
    p.set_defaults(func=_cmd_stress)

    p = sub.add_parser("sweep-passage",
                       help="the narrowest corridor carried through with no contact, per configuration")
    p.add_argument("--models", default="thesis,field", help="obstacle models (default thesis,field)")
    p.add_argument("--layers", default="on,off", help="safety layer settings (default on,off)")
    p.add_argument("--seeds", default="0", help="seeds that must all pass, e.g. 0-4 (default 0)")
    p.add_argument("--min", type=float, default=0.82, help="narrowest width tried [m] (default 0.82)")
    p.add_argument("--max", type=float, default=1.20, help="widest width tried [m] (default 1.20)")
    p.add_argument("--step", type=float, default=0.01, help="width resolution [m] (default 0.01)")
    p.add_argument("--params", default=None, help="controller parameter YAML file")
    p.add_argument("--json", action="store_true", help="print the report as one JSON object on stdout")
    p.set_defaults(func=_cmd_sweep_passage)

    p = sub.add_parser("sweep", help="parameter sweep: dotted overrides x scenarios x seeds")
    p.add_argument("scenarios", nargs="*", help="scenario names or files (or scenarios: in the spec)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUES",
                   help="a swept key and its values, e.g. obstacle.k_obs=[0.5,1,2] (repeat: a grid)")
    p.add_argument("--spec", default=None, help="sweep spec YAML with grid: or runs: (see docs/campaigns.md)")
    p.add_argument("--seeds", default=None, help="seeds, e.g. 0-4 or 0,1,2 (default 0)")
    p.add_argument("--controller", default=None, help="variant MODEL[+MOD...] the points apply to (default field)")
    p.add_argument("--params", default=None, help="controller parameter YAML file")
    p.add_argument("--metrics", default=",".join(("min_clearance_m", "mean_human_force_n",
                                                   "lateral_oscillation_rms_mps", "contacts")),
                   help="comma-separated metrics drawn per parameter")
    p.add_argument("--out", default="runs/sweep", help="output folder (default runs/sweep)")
    _add_campaign_args(p)
    p.add_argument("--json", action="store_true", help="print sweep.json on stdout")
    p.set_defaults(func=_cmd_sweep)

    p = sub.add_parser("tune", help="tune parameters against an objective with Optuna (a shared study)")
    p.add_argument("scenarios", nargs="+", help="scenario names or files every trial runs")
    p.add_argument("--param", action="append", default=[], metavar="KEY=LOW:HIGH[:log][:int]|KEY=[a,b]",
                   help="a tuned dotted key and its range or choices (repeat for several)")
    p.add_argument("--seeds", default="0", help="seeds every trial runs, e.g. 0-2 (default 0)")
    p.add_argument("--controller", default="field", help="variant MODEL[+MOD...] (default field)")
    p.add_argument("--objective", default="mean_human_force_n", help="SPEC metric (default mean_human_force_n)")
    p.add_argument("--aggregate", default="mean", help="over a trial's runs: mean, max or min (default mean)")
    p.add_argument("--direction", default="minimize", help="minimize or maximize (default minimize)")
    p.add_argument("--require", default="success,no_contact",
                   help="what every run must meet: success, no_contact, not_blocked (default success,no_contact)")
    p.add_argument("--trials", type=int, default=20, help="trials this worker adds (default 20)")
    p.add_argument("--storage", default=None, help="Optuna storage URL (default sqlite:///OUT/study.db)")
    p.add_argument("--study", default="loadshare", help="study name in the storage (default loadshare)")
    p.add_argument("--sampler-seed", type=int, default=None, help="seed of this worker's TPE sampler")
    p.add_argument("--params", default=None, help="controller parameter YAML file (the base)")
    p.add_argument("--out", default="runs/tune", help="output folder (default runs/tune)")
    _add_campaign_args(p)
    p.add_argument("--json", action="store_true", help="print tune.json on stdout")
    p.set_defaults(func=_cmd_tune)

    p = sub.add_parser("fuzz", help="adversarial inputs to Controller.step; counts every broken promise")
    p.add_argument("--steps", type=int, default=20000, help="control cycles (default 20000)")
    p.add_argument("--seed", type=int, default=0, help="campaign seed (default 0)")
    p.add_argument("--params", default=None, help="controller parameter YAML file")
    p.add_argument("--json", action="store_true", help="print the counts as one JSON object on stdout")
    p.set_defaults(func=_cmd_fuzz)

    p = sub.add_parser("ros-demo", help="run a scenario over a real ROS master (sim bridge + controller node)")
    p.add_argument("scenario", help="a built-in scenario name or a scenario YAML file")
    p.add_argument("--out", default=None, help="run folder (default: a temporary folder)")
    p.add_argument("--seed", type=_SEED, default=0, help="sensor noise seed, an integer >= 0 (default 0)")
    p.add_argument("--json", action="store_true", help="print the metrics as one JSON object on stdout")
    p.set_defaults(func=_cmd_ros_demo)

    p = sub.add_parser("ros2-demo", help="run a scenario over ROS 2 Jazzy (.venv-ros2: sim bridge + lifecycle node)")
    p.add_argument("scenario", help="a built-in scenario name or a scenario YAML file")
    p.add_argument("--out", default=None, help="run folder (default: a temporary folder)")
    p.add_argument("--seed", type=int, default=0, help="sensor noise seed (default 0)")
    p.add_argument("--json", action="store_true", help="print the metrics as one JSON object on stdout")
    p.set_defaults(func=_cmd_ros2_demo)

    p = sub.add_parser("bench", help="print the benchmark figures (never fails on timing)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--only", default="",
                   help="comma-separated benchmark names, of: " + ", ".join(BENCHMARK_NAMES))
    p.set_defaults(func=_cmd_bench)
    p = sub.add_parser(
        "compile-kernels",
        help="compile the numba kernels into their on-disk cache (once after install; setup does it)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=_cmd_compile_kernels)
    for p in sub.choices.values():
        _add_common_options(p)
    return parser


def _add_common_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("output")
    g.add_argument("-v", "--verbose", action="count", default=0,
                   help="log what happens (-v info, -vv debug) on stderr")
    g.add_argument("-q", "--quiet", action="store_true", help="only errors on stderr: no progress, no log")
    g.add_argument("--log-level", choices=cs.LOG_LEVELS, default=None, help="log level (beats -v and -q)")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``loadshare`` console script."""
    global _QUIET
    cs.install_interrupt_handler()
    with cs.quiet_broken_pipe():
        try:
            args = build_parser().parse_args(argv)
            cs.configure_logging(args.verbose, args.quiet, args.log_level)
            _QUIET = bool(args.quiet)
            return int(args.func(args))
        except LoadshareError as exc:
            print(f"loadshare: error: {exc}", file=sys.stderr)
            return cs.EXIT_BAD_INPUT
        except KeyboardInterrupt:
            print("loadshare: interrupted", file=sys.stderr)
            return cs.EXIT_INTERRUPTED
        except BrokenPipeError:
            raise
        except OSError as exc:  # a folder that cannot be written, a full disk
            print(f"loadshare: error: {exc}", file=sys.stderr)
            return 1
    return 0  # not reached: quiet_broken_pipe exits


if __name__ == "__main__":
    sys.exit(main())
