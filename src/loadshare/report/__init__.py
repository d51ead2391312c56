"""Show and keep every run: thesis plots, top-down animation, 3D video, HTML report, MCAP/bag.

Entry points (each takes a run folder written by ``loadshare run``; see
:mod:`loadshare.sim.runner`)::

    from loadshare.report.plots import write_plots  # (result_or_recording, out_dir) -> [Path]
    from loadshare.report.animate import animate    # (run_dir) -> {"mp4": Path, "gif": Path}
    from loadshare.report.render3d import render    # (run_dir) -> Path (render.mp4)
    from loadshare.report.html import report        # (dir) -> Path (report.html)
    from loadshare.report.export import export      # (run_dir, "mcap" | "bag") -> Path

Importing this package imports nothing heavy; the modules load matplotlib, MuJoCo, imageio or
rosbags only when used.
"""
