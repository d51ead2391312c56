"""Atomic writes: a reader sees the old complete file or the new complete file, never a torn one."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from loadshare.report.atomic import (
    atomic_path,
    remove_stale_temporaries,
    write_bytes_atomic,
    write_npz_atomic,
)

# A child writing a large, incompressible .npz through the atomic writer; says when it starts.
WRITER = textwrap.dedent(
    """
    import sys
    import numpy as np
    from loadshare.report.atomic import write_npz_atomic
    data = np.random.default_rng(int(sys.argv[2])).random(int(sys.argv[3]))
    print("start", flush=True)
    write_npz_atomic(sys.argv[1], {"data": data, "n": np.array(data.size)})
    print("done", flush=True)
    """
)


def _start_writer(target: Path, seed: int, n: int) -> subprocess.Popen[str]:
    proc = subprocess.Popen(
        [sys.executable, "-c", WRITER, str(target), str(seed), str(n)],
        stdout=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None
    assert proc.stdout.readline().strip() == "start"
    return proc


def _complete_npz(path: Path, seed: int, n: int) -> bool:
    expected = np.random.default_rng(seed).random(n)
    with np.load(path) as z:
        return int(z["n"]) == n and np.array_equal(z["data"], expected)


def test_written_file_holds_exactly_the_new_content(tmp_path: Path) -> None:
    p = tmp_path / "a.bin"
    write_bytes_atomic(p, b"first")
    write_bytes_atomic(p, b"second, longer")
    assert p.read_bytes() == b"second, longer"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["a.bin"]
    assert (p.stat().st_mode & 0o777) == 0o644


def test_a_failed_write_keeps_the_previous_file_and_leaves_no_temporary(tmp_path: Path) -> None:
    p = tmp_path / "plot.png"
    write_bytes_atomic(p, b"good")
    with pytest.raises(RuntimeError), atomic_path(p) as tmp:
        tmp.write_bytes(b"half")
        assert tmp.name.startswith(".plot.") and tmp.name.endswith(".part.png")
        raise RuntimeError("writer died")
    assert p.read_bytes() == b"good"
    assert [x.name for x in tmp_path.iterdir()] == ["plot.png"]


def test_npz_written_atomically_loads_back_equal(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    arrays = {"t_s": np.arange(10) * 0.01, "pose": rng.normal(size=(10, 3))}
    p = write_npz_atomic(tmp_path / "recording.npz", arrays)
    with np.load(p) as z:
        assert set(z.files) == {"t_s", "pose"}
        np.testing.assert_array_equal(z["pose"], arrays["pose"])


@pytest.mark.parametrize("delay_s", [0.0, 0.05, 0.2, 0.5])
def test_killing_a_writer_midway_leaves_no_file_or_a_complete_readable_one(
    tmp_path: Path, delay_s: float
) -> None:
    target = tmp_path / "recording.npz"
    n = 3_000_000  # 24 MB of random doubles: compressing it takes a good fraction of a second
    proc = _start_writer(target, seed=7, n=n)
    time.sleep(delay_s)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    if target.exists():
        assert _complete_npz(target, 7, n)
    removed = remove_stale_temporaries(tmp_path)
    assert all(p.name.startswith(".recording.") for p in removed)
    assert sorted(p.name for p in tmp_path.iterdir()) == (
        ["recording.npz"] if target.exists() else []
    )


def test_killing_an_overwrite_midway_keeps_the_previous_complete_file(tmp_path: Path) -> None:
    target = tmp_path / "recording.npz"
    n = 3_000_000
    first = _start_writer(target, seed=1, n=1000)
    assert first.wait() == 0
    assert _complete_npz(target, 1, 1000)
    proc = _start_writer(target, seed=2, n=n)
    time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    # either the old file, untouched, or the new one, complete: never a torn mixture
    try:
        assert _complete_npz(target, 1, 1000)
    except (AssertionError, KeyError):
        assert _complete_npz(target, 2, n)
    with zipfile.ZipFile(target) as z:
        assert z.testzip() is None
    assert os.path.getsize(target) > 0


CHUNKED = textwrap.dedent(
    """
    import sys
    from loadshare.report.atomic import atomic_path
    with atomic_path(sys.argv[1]) as tmp, open(tmp, "wb") as fh:
        for i in range(8):
            fh.write(bytes([i]) * 1_000_000)
            fh.flush()
            if i == 3:
                print("half", flush=True)
                sys.stdin.readline()  # blocks: the parent kills us here, mid-file
    """
)


def test_a_writer_killed_with_half_its_bytes_written_leaves_the_target_absent(
    tmp_path: Path,
) -> None:
    target = tmp_path / "big.bin"
    proc = subprocess.Popen(
        [sys.executable, "-c", CHUNKED, str(target)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None
    assert proc.stdout.readline().strip() == "half"
    partial = [p for p in tmp_path.iterdir() if p.name.startswith(".big.")]
    assert len(partial) == 1 and partial[0].stat().st_size == 4_000_000
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not target.exists()
    assert remove_stale_temporaries(tmp_path) == partial
    assert list(tmp_path.iterdir()) == []


RUN = textwrap.dedent(
    """
    import sys
    from loadshare.cli_support import install_interrupt_handler
    from loadshare.sim import load_scenario, run_scenario
    # as the command line does: a Ctrl-C landing in a finaliser (a numba object's __del__) is
    # re-delivered instead of swallowed by Python (then the run would go on and exit 0)
    install_interrupt_handler()
    def progress(t_s, total_s):
        print(f"progress {t_s:.1f}", flush=True)
    run_scenario(load_scenario("frontal").with_duration(20.0), seed=0, progress=progress,
                 out_dir=sys.argv[1])
    """
)


def _start_run(out: Path) -> subprocess.Popen[str]:
    proc = subprocess.Popen(
        [sys.executable, "-c", RUN, str(out)], stdout=subprocess.PIPE, text=True
    )
    assert proc.stdout is not None
    while True:  # the control loop is running, past the first cycles' kernel loading
        line = proc.stdout.readline()
        assert line.startswith("progress"), line
        if float(line.split()[1]) >= 1.0:
            return proc


def test_interrupting_a_run_saves_a_complete_recording_of_the_cycles_so_far(tmp_path: Path) -> None:
    import json

    proc = _start_run(tmp_path)
    proc.send_signal(signal.SIGINT)
    try:  # a hang is a failure, not a stuck suite (it once hung closing the costmap thread)
        rc = proc.wait(timeout=120.0)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise
    assert rc != 0  # the interrupt is re-raised after saving
    with np.load(tmp_path / "recording.npz") as z:
        n = len(z["t_s"])
        assert 0 < n < 2000
        assert all(
            len(z[k]) == n for k in ("base_pose_odom", "wrench_ext", "status", "clearance_m")
        )
        assert json.loads(str(z["meta_json"]))["interrupted"] is True
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["interrupted"] is True and metrics["duration_s"] == pytest.approx(n * 0.01)


def test_killing_a_run_leaves_no_recording_or_a_complete_one(tmp_path: Path) -> None:
    proc = _start_run(tmp_path)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    if (tmp_path / "recording.npz").exists():
        with zipfile.ZipFile(tmp_path / "recording.npz") as z:
            assert z.testzip() is None
    names = [p.name for p in tmp_path.iterdir() if not p.name.startswith(".")]
    assert set(names) <= {"recording.npz", "metrics.json"}
