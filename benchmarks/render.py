"""Benchmark: offscreen rendering speed, the cost of video, and the cost of Rerun logging.

Measures, in one process (so ratios compare like with like):

1. frames per second of ``VideoRecorder`` frames at 1280×720 (render + caption + H.264 encode)
   on the arena of scenario I, chase camera, for the ``full`` and ``fast`` qualities;
2. the wall time of episodes with the Rerun recorder vs without: the full kinematic episode
   and the full mujoco episode (medians of ``--repeats``);
3. the wall time of a mujoco episode (``--steps`` steps) with video vs without.

Usage::

    python benchmarks/render.py [--steps 10] [--repeats 3] [--planner nbo]
                                [--out benchmarks/results/render.md]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

import aavsim.output.video as render
from aavsim.config import load_scenario
from aavsim.output.recorder import RerunRecorder
from aavsim.sim.episode import Observer, run_episode


class _TimedFrames(render.VideoRecorder):
    """The video recorder, timing every frame (render + overlays + caption + encode)."""

    seconds = 0.0
    cpu_seconds = 0.0
    renders = 0

    def _grab(self, sim_time_s: float) -> None:
        t0, c0 = time.perf_counter(), time.process_time()
        super()._grab(sim_time_s)
        if self.frames > 1:  # frame 0 warms up (GL context, first upload)
            self.seconds += time.perf_counter() - t0
            self.cpu_seconds += time.process_time() - c0
            self.renders += 1


def frames_per_second(quality: str, overlays: bool, steps: int, tmp: Path) -> tuple[float, int, str, float]:
    """Rendered frames/s of the recorder at 1280×720 on a real mujoco episode (scenario I, nbo,
    chase camera, 20 fps of sim time): frames rendered after the first over the wall time spent
    making and writing them (a frame is written more than once when the sub-steps are further
    apart than frames); the frames written; and the process CPU time per rendered frame (ms; all
    threads, so llvmpipe's rasteriser threads count; the ffmpeg encoder is a separate process)."""
    video = _TimedFrames(tmp / f"fps_{quality}_{overlays}.mp4", quality=quality, overlays=overlays)
    run_episode(load_scenario("I"), "nbo", "mujoco", 0, max_steps=steps, observers=[video])
    n = video.renders
    return n / video.seconds, video.frames, video.gl_renderer, 1e3 * video.cpu_seconds / n


class _Timed(Observer):
    """Forwards observer calls and sums the wall time spent inside them (s)."""

    def __init__(self, inner: Any) -> None:
        self.inner, self.seconds = inner, 0.0

    def _call(self, name: str, *args: Any) -> None:
        t0 = time.perf_counter()
        getattr(self.inner, name)(*args)
        self.seconds += time.perf_counter() - t0

    def on_start(self, start: Any) -> None:
        self._call("on_start", start)

    def on_step(self, record: Any, truth: Any) -> None:
        self._call("on_step", record, truth)

    def on_end(self, result: Any) -> None:
        self._call("on_end", result)


def logging_overhead(s: Any, planner: str, fidelity: str, repeats: int, tmp: Path
                     ) -> dict[str, float]:
    """Medians over interleaved repeats, without and with the recorder: wall time (s), process
    CPU time (s, all threads, so Rerun's encoder threads count), the share of the logged
    episode's wall time spent inside the recorder's calls, and the episode's steps."""
    rows: dict[str, list[float]] = {k: [] for k in ("wall0", "wall1", "cpu0", "cpu1", "inside")}
    steps = 0
    for r in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        run_episode(s, planner, fidelity, 0)
        rows["wall0"].append(time.perf_counter() - w0)
        rows["cpu0"].append(time.process_time() - c0)
        ob = _Timed(RerunRecorder(tmp / f"{fidelity}{r}.rrd"))
        w0, c0 = time.perf_counter(), time.process_time()
        steps = run_episode(s, planner, fidelity, 0, observers=[ob]).steps
        rows["wall1"].append(time.perf_counter() - w0)
        rows["cpu1"].append(time.process_time() - c0)
        rows["inside"].append(ob.seconds / rows["wall1"][-1])
    out = {k: statistics.median(v) for k, v in rows.items()}
    out["steps"] = steps
    return out


def timed(fn: Any) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=10, help="mujoco episode length (steps of 1 s)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--video-steps", type=int, default=3,
                    help="episode steps per fps measurement (20 frames each); full quality uses 1")
    ap.add_argument("--planner", default="nbo")
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "render.md")
    args = ap.parse_args()
    import mujoco

    tmp = Path(tempfile.mkdtemp(prefix="aavsim_bench_render_"))
    s = load_scenario("I")
    lines: list[str] = []

    fps: dict[tuple[str, bool], tuple[float, int, float]] = {}
    gl = ""
    for quality, overlays in (("fast", True), ("fast", False), ("full", True)):
        steps = args.video_steps if quality == "fast" else 1
        rate, frames, gl, cpu_ms = frames_per_second(quality, overlays, steps, tmp)
        fps[quality, overlays] = (rate, frames, cpu_ms)
        print(f"fps {quality} overlays={overlays}: {rate:.2f} ({frames} frames, {cpu_ms:.1f} CPU ms/frame, {gl})",
              flush=True)

    # Rerun logging overhead: whole episodes, interleaved, medians of repeats.
    run_episode(s, args.planner, "kinematic", 0)  # warm-up (imports, caches)
    cost = {f: logging_overhead(s, args.planner, f, args.repeats, tmp) for f in ("kinematic", "mujoco")}
    for f, c in cost.items():
        print(f"{f}: {c}", flush=True)

    # Video: a mujoco episode of --steps steps with and without (chase, 1280x720, 20 fps, auto).
    n = args.steps
    plain_m = timed(lambda: run_episode(s, args.planner, "mujoco", 0, max_steps=n))
    video = render.VideoRecorder(tmp / "m.mp4")
    video_m = timed(lambda: run_episode(s, args.planner, "mujoco", 0, max_steps=n, observers=[video]))
    print(f"mujoco {n} steps: plain {plain_m:.2f} s, video {video_m:.2f} s ({video.frames} frames)",
          flush=True)

    lines += [
        "# Rendering and logging benchmark",
        "",
        f"Command: `python benchmarks/render.py --steps {n} --repeats {args.repeats} "
        f"--video-steps {args.video_steps} --planner {args.planner}`",
        "",
        f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores (shared with "
        f"other jobs while measured), GL renderer `{gl or 'unknown'}`, "
        f"MUJOCO_GL={os.environ.get('MUJOCO_GL', '')}, mujoco {mujoco.__version__}; load average "
        f"at the end {os.getloadavg()[0]:.1f}.",
        "",
        "## Offscreen frames at 1280×720 (render + overlays + caption + H.264 encode)",
        "",
        "Frames of a real mujoco episode (scenario I, nbo, chase camera, 20 frames per simulated "
        "second), frame 0 excluded (GL warm-up). The MuJoCo world calls back at every control update "
        "(0.1 s), so each rendered frame is written twice at 20 fps; the rate is of rendered frames "
        "(render + overlays + caption + writing its copies to the encoder).",
        "",
        "| quality | overlays | frames written | rendered frames/s | wall ms/render | CPU ms/render |",
        "| --- | --- | --- | --- | --- | --- |",
        *[f"| {q} | {'on' if o else 'off'} | {fr} | {r:.2f} | {1e3 / r:.1f} | {c:.1f} |"
          for (q, o), (r, fr, c) in fps.items()],
        "",
        "`auto` (the default) picks `fast` on a software rasteriser such as llvmpipe, `full` on a GPU.",
        "",
        f"## Episode with video vs without (mujoco, {args.planner}, scenario I, {n} steps, 20 fps)",
        "",
        "| run | wall s | ratio |",
        "| --- | --- | --- |",
        f"| no observers | {plain_m:.2f} | 1.00 |",
        f"| video, auto quality ({video.frames} frames) | {video_m:.2f} | {video_m / plain_m:.2f} |",
        "",
        f"Video cost per simulated second: {(video_m - plain_m) / n:.1f} s of wall time.",
        "",
        "## Rerun logging overhead",
        "",
        "| episode | wall s, plain → logged | CPU s, plain → logged | CPU overhead | wall overhead "
        "| time inside the recorder |",
        "| --- | --- | --- | --- | --- | --- |",
        *[f"| {f}, {args.planner}, scenario I, full episode ({int(c['steps'])} steps) | "
          f"{c['wall0']:.3f} → {c['wall1']:.3f} | {c['cpu0']:.3f} → {c['cpu1']:.3f} | "
          f"{100 * (c['cpu1'] / c['cpu0'] - 1):+.1f} % | {100 * (c['wall1'] / c['wall0'] - 1):+.1f} % | "
          f"{100 * c['inside']:.1f} % |" for f, c in cost.items()],
        "",
        f"Medians of {args.repeats} interleaved repeats. CPU time is the process's (all threads, "
        "Rerun's encoder and file threads included) and is the figure to trust here: other jobs "
        "shared the 2 cores, so wall times mostly measure waiting for a core. \"Time inside the "
        "recorder\" is the share of the logged episode's wall time spent in its "
        "`on_start`/`on_step`/`on_end`.",
        "",
        "The recorder buffers each step's rows in numpy and sends them column-wise "
        "(`send_columns`) every 50 steps and at the end.",
    ]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
