"""``physdyn bench``: how fast :func:`physdyn.refine` runs on this machine, no data needed.

The input is the demo's (:mod:`physdyn.demo`): the procedural walk up three
stairs, turned into an estimate by :func:`physdyn.synthetic.corrupt` (seed 0),
at 60 fps, played forward and backward until it has ``frames`` frames (so the
motion stays continuous), on the demo's staircase. :func:`physdyn.refine` runs
``repeat`` times with one preset; reported are the frames per second of the
fastest and the median run, and the fastest run's wall time per frame split by
stage (:attr:`physdyn.RefinedMotion.timings`), its QP statuses and the share of
frames the active-set hot start solved (:mod:`physdyn.active_set`).

Timings on a shared machine are noisy: compare runs made in one process, and
take the fastest as the machine's speed. The full study, physdyn's QP against the
earlier published formulation on the same states, is ``benchmarks/optimizer.py``
in the source tree, with its results in ``benchmarks/RESULTS.md``.
"""

from __future__ import annotations

import os
import platform
import statistics
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["STAGES", "BenchResult", "machine", "run_bench"]

#: Stages of :attr:`physdyn.RefinedMotion.timings`, in the order a frame runs them.
STAGES = ("reference", "dynamics", "assembly", "solve", "integration")

#: Packages whose versions the machine line reports.
PACKAGES = ("numpy", "pin", "proxsuite", "numba")


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def machine(packages: Sequence[str] = PACKAGES) -> str:
    """One line: OS, CPU, cores, Python, the versions of ``packages`` and BLAS threads."""
    versions = []
    for name in packages:
        try:
            versions.append(f"{name} {metadata.version(name)}")
        except metadata.PackageNotFoundError:
            versions.append(f"{name} not installed")
    threads = os.environ.get("OPENBLAS_NUM_THREADS", "unset")
    return (
        f"{platform.platform()}; CPU {_cpu_model()}, {os.cpu_count()} cores (shared); "
        f"Python {platform.python_version()}; {', '.join(versions)}; "
        f"OPENBLAS_NUM_THREADS={threads}"
    )


@dataclass(frozen=True)
class BenchResult:
    """What :func:`run_bench` measured.

    Attributes:
        frames: Frames refined per run.
        preset: The configuration's preset name.
        seconds: (repeat,) wall time of each run [s].
        per_frame: The fastest run's wall time per frame of each stage of
            :data:`STAGES` [s].
        statuses: The fastest run's QP statuses, name -> frames.
        hot_start: Share of the fastest run's frames solved by the active-set hot start.
        machine: The machine line (:func:`machine`).
    """

    frames: int
    preset: str
    seconds: tuple[float, ...]
    per_frame: dict[str, float]
    statuses: dict[str, int]
    hot_start: float
    machine: str

    @property
    def best_fps(self) -> float:
        """Frames per second of the fastest run."""
        return self.frames / min(self.seconds)

    @property
    def median_fps(self) -> float:
        """Frames per second of the median run."""
        return self.frames / statistics.median(self.seconds)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready fields, with the frame rates and times per frame in µs."""
        return {
            "frames": self.frames,
            "preset": self.preset,
            "seconds": list(self.seconds),
            "best_fps": self.best_fps,
            "median_fps": self.median_fps,
            "per_frame_us": {k: v * 1e6 for k, v in self.per_frame.items()},
            "statuses": self.statuses,
            "hot_start": self.hot_start,
            "machine": self.machine,
        }

    def table(self) -> str:
        """The report as text: frame rates, then the fastest run's stages."""
        wall = min(self.seconds) / self.frames
        rows = [
            ("frames/s, fastest run", f"{self.best_fps:,.0f}"),
            (f"frames/s, median of {len(self.seconds)}", f"{self.median_fps:,.0f}"),
            ("wall per frame", f"{wall * 1e6:,.0f} µs"),
            *((f"  {k}", f"{v * 1e6:,.0f} µs") for k, v in self.per_frame.items()),
        ]
        width = max(len(r[0]) for r in rows)
        lines = [f"{name:<{width}}  {value:>10}" for name, value in rows]
        statuses = ", ".join(f"{n} {name}" for name, n in self.statuses.items())
        return "\n".join(
            [
                f"physdyn bench: refine, preset '{self.preset}', {self.frames} frames at 60 fps "
                "(the demo's walk up 3 stairs, forward and back)",
                *lines,
                f"statuses: {statuses}; the active-set hot start solved "
                f"{self.hot_start:.1%} of the frames",
                f"machine: {self.machine}",
            ]
        )


def bench_motion(frames: int, seed: int = 0) -> tuple[Any, Any, Any]:
    """The benchmark's input: (estimate with ``frames`` frames, body, scene).

    The demo's corrupted walk, then the same walk backward, forward, ... (each copy
    starts where the last one ended), cut to ``frames``.
    """
    from physdyn import synthetic
    from physdyn.body import Humanoid
    from physdyn.demo import DEMO_N_STEPS, demo_scene

    body, scene = Humanoid.default(), demo_scene()
    gt = synthetic.walk(body, n_steps=DEMO_N_STEPS, scene=scene)
    est = synthetic.corrupt(gt, seed=seed, body=body)
    T = est.n_frames
    index = np.arange(frames) % (2 * T - 2)
    index = np.where(index < T, index, 2 * T - 2 - index)  # 0 .. T-1, T-2 .. 1, 0 ..
    motion = replace(
        est,
        poses=est.poses[index],
        pelvis=est.pelvis[index],
        joints=None,
        contacts=None if est.contacts is None else est.contacts[index],
    )
    return motion, body, scene


def run_bench(
    frames: int = 3000, repeat: int = 3, preset: str = "default", progress: bool | None = False
) -> BenchResult:
    """Time :func:`physdyn.refine` on :func:`bench_motion`.

    Args:
        frames: Frames per run (>= 2).
        repeat: Runs (>= 1); the fastest is the machine's speed.
        preset: A name of :data:`physdyn.config.PRESETS`.
        progress: Progress bar of each run (None: when stderr is a terminal).

    Returns:
        The :class:`BenchResult`.

    Raises:
        InputError: frames < 2, repeat < 1 or an unknown preset.
    """
    from physdyn.config import Config
    from physdyn.errors import InputError
    from physdyn.qp import QPStatus
    from physdyn.refinement import refine

    if frames < 2:
        raise InputError("bench", "frames", "2 or more", repr(frames))
    if repeat < 1:
        raise InputError("bench", "repeat", "1 or more", repr(repeat))
    cfg = Config.preset(preset)
    motion, body, scene = bench_motion(frames)
    refine(motion.slice(0, 60), body=body, scene=scene, config=cfg, progress=False)  # JIT warm-up
    seconds, best = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = refine(motion, body=body, scene=scene, config=cfg, progress=progress)
        seconds.append(time.perf_counter() - t0)
        if seconds[-1] == min(seconds):
            best = result
    assert best is not None
    codes, counts = np.unique(best.status & 15, return_counts=True)
    return BenchResult(
        frames=frames,
        preset=cfg.name,
        seconds=tuple(seconds),
        per_frame={k: best.timings.get(k, 0.0) / frames for k in STAGES},
        statuses={
            QPStatus.NAMES.get(int(c), f"status {int(c)}"): int(n)
            for c, n in zip(codes, counts, strict=True)
        },
        hot_start=float(np.mean(best.kkt_solves > 0)),
        machine=machine(),
    )
