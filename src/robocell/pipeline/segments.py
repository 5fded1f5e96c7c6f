"""Robot programs as coordination segments.

A robot's program is its route turned into segments: motion (home -> first task), process (the
robot stands still at the task configuration), motion, process, ..., motion (last task -> home).
A robot may wait only before a segment (at a via-point). Segment k of robot r has a duration; a
motion segment carries its `Motion` (time -> configuration), a process segment its configuration.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class Segment:
    kind: str                   # "motion" | "process"
    duration: float             # s
    q_start: np.ndarray
    q_end: np.ndarray
    task: str | None = None     # process segments: the task done
    motion: object | None = None  # motion segments: robocell.motion.Motion

    def pieces(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """The straight joint-space pieces the segment's geometric path consists of."""
        if self.kind == "process" or self.motion is None:
            return [(self.q_start, self.q_start)]
        w = np.asarray(self.motion.waypoints)
        return [(w[i], w[i + 1]) for i in range(len(w) - 1)] or [(w[0], w[0])]

    def q_at(self, t: float) -> np.ndarray:
        """Configuration t seconds after the segment started (clamped)."""
        if self.kind == "process" or self.motion is None:
            return self.q_start
        return np.asarray(self.motion.q_at(min(max(t, 0.0), self.duration)))


@dataclass(frozen=True, eq=False)
class RobotProgram:
    robot: str
    home: np.ndarray
    route: tuple[tuple[str, np.ndarray], ...]   # (task, configuration) in order
    segments: tuple[Segment, ...]

    @property
    def durations(self) -> list[float]:
        return [s.duration for s in self.segments]

    def trajectory(self, starts, *, dt: float = 0.05) -> np.ndarray:
        """Rows [t, q1..q6] of the timed program (waits included), sampled every `dt` seconds inside
        motions and at every segment boundary; linear interpolation between rows follows the
        motion within its own sampling error (the motions' own waypoints are always rows)."""
        rows = []
        for seg, t0 in zip(self.segments, starts):
            if seg.kind == "process" or seg.motion is None:
                rows.append([t0, *seg.q_start])
                rows.append([t0 + seg.duration, *seg.q_start])
                continue
            ts = set(np.arange(0.0, seg.duration, dt).tolist())
            ts.update(float(t) for t in np.asarray(seg.motion.times))
            ts.add(seg.duration)
            for t in sorted(ts):
                rows.append([t0 + t, *seg.q_at(t)])
        a = np.asarray(rows, dtype=float)
        # drop exact duplicate rows (same time and configuration)
        keep = np.ones(len(a), dtype=bool)
        keep[1:] = np.any(np.abs(np.diff(a, axis=0)) > 1e-12, axis=1)
        return a[keep]
