"""A tiny independent 1-D world for the lazy loop: point robots on a line, radius RAD.

Robot r has via-point positions P[r][0..n]; segment k moves linearly from P[k] to P[k+1] in
durations[k] s. A cell (segment i of a, segment j of b) collides iff the two swept intervals come
closer than RAD (a certified check over the closed segments, as the geometry package provides).
"""
import numpy as np
import pytest

RAD = 0.5


class LineWorld:
    RAD = RAD

    def __init__(self, num_robots, num_segments, seed, home_spread=0.3):
        rng = np.random.default_rng(seed)
        self.names = [f"R{r + 1}" for r in range(num_robots)]
        self.P, self.D = {}, {}
        for r, name in enumerate(self.names):
            home = 3.0 * r
            p = [home, home + rng.uniform(-home_spread, home_spread)]
            for _ in range(num_segments - 3):
                p.append(home + rng.uniform(-2.2, 2.2))
            p += [home + rng.uniform(-home_spread, home_spread), home]
            self.P[name] = np.array(p)
            self.D[name] = np.round(rng.uniform(0.3, 1.5, num_segments), 3).tolist()
        self.calls = 0

    def hull(self, r, k):
        a, b = self.P[r][k], self.P[r][k + 1]
        return min(a, b), max(a, b)

    def oracle(self, ra, i, rb, j):
        self.calls += 1
        lo_a, hi_a = self.hull(ra, i)
        lo_b, hi_b = self.hull(rb, j)
        gap = max(lo_b - hi_a, lo_a - hi_b, 0.0)
        return gap < RAD

    def position(self, r, starts, t):
        s = np.asarray(starts[r]); d = np.asarray(self.D[r]); p = self.P[r]
        k = np.searchsorted(s, t, side="right") - 1
        if k < 0:
            return p[0]
        if t < s[k] + d[k]:
            return p[k] + (p[k + 1] - p[k]) * (t - s[k]) / d[k]
        return p[k + 1]

    def min_distance(self, starts):
        """Exact minimum distance over time between every robot pair (piecewise-linear motions)."""
        times = sorted({0.0} | {float(x) for r in self.names for x in starts[r]}
                       | {float(s + d) for r in self.names for s, d in zip(starts[r], self.D[r])})
        best = np.inf
        for x in range(len(self.names)):
            for y in range(x + 1, len(self.names)):
                a, b = self.names[x], self.names[y]
                for t0, t1 in zip(times, times[1:]):
                    f0 = self.position(a, starts, t0) - self.position(b, starts, t0)
                    f1 = self.position(a, starts, t1 - 1e-12) - self.position(b, starts, t1 - 1e-12)
                    m = 0.0 if f0 * f1 < 0 else min(abs(f0), abs(f1))
                    best = min(best, m)
        return best


@pytest.fixture
def line_world():
    return LineWorld
