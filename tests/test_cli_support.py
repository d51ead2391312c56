"""The command line as a ROS user meets it (issue 17, items 1–4 and 7–10): real subprocesses, real
runs of a short scenario, real pipes and signals."""

from __future__ import annotations

import json
import os
import re
import signal
import stat
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from loadshare import cli, cli_support
from loadshare.report.artefacts import RUN_ARTEFACTS

EXE = [sys.executable, "-m", "loadshare.cli"]
# A short frontal pull whose file pins the thesis model, as the thesis experiments' files do.
PINNED = textwrap.dedent("""\
    description: a short frontal pull whose file pins the thesis model
    duration_s: 1.0
    world:
      obstacles:
        - {name: box, shape: box, position_m: [1.9, 0.0], size_m: [0.356, 0.356, 0.6]}
    human:
      model: force_profile
      frame: robot
      segments:
        - {kind: step, start_s: 0.2, force_n: [6.0, 0.0, 0.0]}
    controller:
      obstacle: {model: thesis}
    """)


def _run(*args: str, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*EXE, *args], capture_output=True, text=True, timeout=timeout, check=False)


def _one_error_line(proc: subprocess.CompletedProcess[str]) -> str:
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.returncode == 2, proc.stderr
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("loadshare: error: ")
    return lines[0]


@pytest.fixture(scope="module")
def pinned(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("scenario") / "pinned.yaml"
    path.write_text(PINNED)
    return path


def test_the_controller_flag_beats_the_model_the_scenario_file_pins_and_says_where_it_came_from(
        pinned: Path, tmp_path: Path) -> None:
    proc = _run("run", str(pinned), "--controller", "field", "--out", str(tmp_path / "f"), "--json")
    assert proc.returncode == 0, proc.stderr
    metrics = json.loads(proc.stdout)
    assert metrics["controller"] == "field" and metrics["controller_source"] == "--controller"
    assert json.loads((tmp_path / "f" / "metrics.json").read_text())["controller"] == "field"
    assert "obstacle model field, from --controller" in proc.stderr
    proc = _run("run", str(pinned), "--out", str(tmp_path / "t"), "--json")
    metrics = json.loads(proc.stdout)
    assert metrics["controller"] == "thesis"
    assert metrics["controller_source"] == "scenario file pinned.yaml"


def test_a_rerun_removes_the_previous_runs_videos_exports_and_report_and_keeps_other_files(
        pinned: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    out.mkdir()
    stale = ("topdown.gif", "topdown.mp4", "render.mp4", "run.mcap", "run.bag", "report.html")
    for name in (*stale, "notes.txt"):
        (out / name).write_text("from an earlier run")
    proc = _run("run", str(pinned), "--out", str(out), "-v")
    assert proc.returncode == 0, proc.stderr
    assert not any((out / n).exists() for n in stale)
    assert (out / "notes.txt").read_text() == "from an earlier run"
    assert "removed the previous run's" in proc.stderr
    assert (out / "recording.npz").stat().st_size > 0


def test_the_recording_is_0644_like_every_other_output_and_metrics_have_no_negative_zero(
        pinned: Path, tmp_path: Path) -> None:
    # The box is out of reach: no obstacle force, so the braking work is an empty sum (was -0.0).
    proc = _run("run", str(pinned), "--out", str(tmp_path), "--json")
    assert proc.returncode == 0, proc.stderr
    modes = {p.name: stat.S_IMODE(p.stat().st_mode) for p in tmp_path.iterdir()}
    assert modes["recording.npz"] == 0o644 and set(modes.values()) == {0o644}
    text = (tmp_path / "metrics.json").read_text()
    assert not re.search(r"-0\.0(?![0-9])", text)
    assert json.loads(text)["obstacle_braking_work_j"] == 0.0


def test_compare_prints_a_compact_table_and_report_makes_one_page_of_a_compare_folder(
        pinned: Path, tmp_path: Path) -> None:
    out = tmp_path / "cmp"
    proc = _run("compare", str(pinned), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    table = [line for line in lines if line.startswith("pinned")]
    assert len(table) == 2 and all(len(line) <= 120 for line in [lines[0], *table])
    header = lines[0].split()
    assert header[:3] == ["scenario", "model", "ok"]
    full = (out / "compare.md").read_text().splitlines()[0]
    assert full.count("|") - 1 > 30  # every metric for each controller stays in compare.md
    proc = _run("report", str(out), "--json")
    assert proc.returncode == 0, proc.stderr
    page = Path(json.loads(proc.stdout)["report"]).read_text()
    assert "pinned/thesis" in page and "pinned/field" in page


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (("run", "frontal", "--seed", "-1"), "--seed = '-1'"),
        (("compare", "frontal", "--seed", "-1"), "--seed = '-1'"),
        (("stress", "--seed", "-1"), "--seed = '-1'"),
        (("stress", "--episodes", "0"), "--episodes = '0'"),
        (("run", "frontal", "--out", "/dev/null/x"), "--out = '/dev/null/x'"),
        (("compare", "frontal", "--out", "/dev/null/x"), "--out = '/dev/null/x'"),
        (("ros-demo", "frontal", "--out", "/dev/null/x"), "--out = '/dev/null/x'"),
        (("animate", "/nonexistent"), "/nonexistent has no recording.npz"),
        (("render", "/nonexistent"), "/nonexistent has no recording.npz"),
        (("example", "--pull", "nan"), "--pull = 'nan'"),
        (("example", "--pull", "1e9"), "--pull = '1e9'"),
        (("bench", "--only", "nonsense"), "--only = 'nonsense': must be one of control_step"),
        (("run", "frontal", "--controller", "bogus"), "--controller"),
        (("nosuchcommand",), "invalid choice"),
    ],
)
def test_every_bad_input_exits_2_with_one_line(args: tuple[str, ...], fragment: str) -> None:
    assert fragment in _one_error_line(_run(*args))


def test_bench_help_names_the_valid_benchmarks_and_they_are_the_real_ones() -> None:
    from loadshare.bench import available_benchmarks

    assert tuple(available_benchmarks()) == cli.BENCHMARK_NAMES
    help_text = " ".join(_run("bench", "--help").stdout.split())
    assert ", ".join(cli.BENCHMARK_NAMES) in help_text


def test_a_closed_pipe_ends_the_command_quietly() -> None:
    # The reader closes the pipe before the command writes (as `| head -c 100` may).
    proc = subprocess.Popen([*EXE, "scenarios", "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) in (0, cli_support.EXIT_BROKEN_PIPE)
    assert "Traceback" not in err and "BrokenPipeError" not in err


def test_an_interrupt_inside_a_finaliser_still_stops_the_program() -> None:
    # Python swallows an exception raised in __del__ ("Exception ignored in ...", the llvmlite
    # traceback of the issue) and runs on; the handler re-delivers the interrupt outside it.
    script = textwrap.dedent("""\
        import os, signal, time
        from loadshare import cli_support
        cli_support.install_interrupt_handler()
        class Finaliser:
            def __del__(self):
                os.kill(os.getpid(), signal.SIGINT)
                t0 = time.monotonic()
                while time.monotonic() - t0 < 0.2:
                    pass
        try:
            Finaliser()
            time.sleep(10)
            print("ran on")
        except KeyboardInterrupt:
            print("interrupted")
        """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60,
                          check=False)
    assert proc.stdout.strip() == "interrupted"
    assert "Exception ignored" not in proc.stderr


def test_an_interrupt_landing_where_numba_boxes_a_result_is_delivered_after_it() -> None:
    # Compiled code calls numba.core.serialize._numba_unpickle to box each returned array's dtype
    # and does not pass on an error raised there: a Ctrl-C landing in it was lost (a stress run
    # interrupted about once in 40 finished every episode and returned 0). The handler re-delivers it.
    script = textwrap.dedent("""\
        import signal, sys, time
        import numba, numpy as np
        from loadshare import cli_support
        @numba.njit(cache=False)
        def boxed(n):
            return np.zeros(n)
        frames = []
        def profile(frame, event, arg):
            if event == "call" and frame.f_code.co_name == "_numba_unpickle" and not frames:
                frames.append(frame)
        boxed(2)
        sys.setprofile(profile)
        boxed(3)
        sys.setprofile(None)
        assert frames, "no _numba_unpickle call seen"
        cli_support.install_interrupt_handler()
        try:
            cli_support._on_sigint(signal.SIGINT, frames[0])
            print("deferred")
            t0 = time.monotonic()
            while time.monotonic() - t0 < 10.0:
                pass
            print("ran on")
        except KeyboardInterrupt:
            print("interrupted")
        """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120,
                          check=False)
    assert proc.stdout.split() == ["deferred", "interrupted"], proc.stderr


def test_ctrl_c_during_a_run_exits_130_with_one_line_and_keeps_what_was_recorded(tmp_path: Path) -> None:
    proc = subprocess.Popen([*EXE, "run", "frontal", "--out", str(tmp_path), "-vv"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    # Interrupt once the loop runs (its first debug line, at 0.5 simulated seconds), not in the set-up.
    assert proc.stderr is not None
    for line in proc.stderr:
        if "DEBUG: frontal: t = " in line:
            break
    os.kill(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == cli_support.EXIT_INTERRUPTED, err
    assert "Traceback" not in err and "Exception ignored" not in err
    assert err.strip().splitlines()[-1] == "loadshare: interrupted"
    assert json.loads((tmp_path / "metrics.json").read_text())["interrupted"] is True


def test_version_and_log_level_options() -> None:
    from importlib.metadata import version

    proc = _run("--version")
    assert proc.returncode == 0 and proc.stdout.strip() == f"loadshare {version('loadshare')}"
    for args in (("scenarios", "-q"), ("scenarios", "-vv"), ("scenarios", "--log-level", "debug")):
        assert _run(*args).returncode == 0
    assert "--log-level" in _one_error_line(_run("scenarios", "--log-level", "loud"))


def test_long_steps_show_one_progress_line_when_stderr_is_not_a_terminal(pinned: Path, tmp_path: Path) -> None:
    assert _run("run", str(pinned), "--out", str(tmp_path)).returncode == 0
    proc = _run("animate", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    assert re.search(r"^animate .* \.\.\.$", proc.stderr, re.M)
    assert "animate" not in _run("animate", str(tmp_path), "-q").stderr


def test_the_first_run_after_set_up_is_announced_while_numba_compiles(tmp_path: Path) -> None:
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "kernels.py").write_text("import numba\n@numba.njit(cache=True)\ndef f(x):\n    return x\n")
    (pkg / "more_kernels.py").write_text("import numba\n@numba.njit(cache=True)\ndef g(x):\n    return x\n")
    (pkg / "plain.py").write_text("x = 1\n")
    assert cli_support.numba_cache_missing(pkg)
    (pkg / "__pycache__").mkdir()
    (pkg / "__pycache__" / "kernels.f-3.py311.nbi").write_bytes(b"")
    assert not cli_support.numba_cache_missing(pkg)  # compiled once: the rest compile in seconds
    assert not cli_support.numba_cache_missing(tmp_path / "empty_pkg_without_kernels")


def test_the_artefact_list_names_every_file_a_run_folders_commands_write() -> None:
    from loadshare.report import animate, export, html, plots, render3d
    from loadshare.sim import recording, runner

    written = {animate.MP4_FILE, animate.GIF_FILE, render3d.VIDEO_FILE, html.REPORT_FILE,
               recording.RECORDING_FILE, runner.METRICS_FILE, *export.OUT_FILES.values(), *plots.PLOT_FILES}
    assert written == set(RUN_ARTEFACTS)


def test_start_time_takes_epoch_seconds_or_iso_8601_and_rejects_the_rest() -> None:
    parse = cli_support.epoch_time("--start-time")
    assert parse("1797000000.5") == 1797000000.5
    assert parse("2026-12-20T16:00:00Z") == parse("2026-12-20T17:00:00+01:00") == 1797782400.0
    assert "--start-time = 'soon'" in _one_error_line(_run("export", "x", "--start-time", "soon"))
