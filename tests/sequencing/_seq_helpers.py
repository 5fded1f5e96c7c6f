"""Shared helpers of the sequencing tests."""
import itertools

import numpy as np


def random_clusters(rng, sizes) -> list[list[int]]:
    """A random partition of nodes 0..sum(sizes)-1 into clusters of the given sizes."""
    perm = rng.permutation(int(sum(sizes)))
    clusters, k = [], 0
    for s in sizes:
        clusters.append([int(v) for v in perm[k:k + s]])
        k += s
    return clusters


def brute_force(cost, clusters, precs, start, closed):
    """Enumerate every cluster order and node choice (independent of the solvers' code)."""
    m = len(clusters)
    best = np.inf
    for perm in itertools.permutations(range(m)):
        if start is not None and perm[0] != start:
            continue
        pos = {c: i for i, c in enumerate(perm)}
        if any(pos[a] >= pos[b] for a, b in precs):
            continue
        for nodes in itertools.product(*[clusters[c] for c in perm]):
            c = sum(cost[nodes[i], nodes[i + 1]] for i in range(m - 1))
            if closed:
                c += cost[nodes[-1], nodes[0]]
            best = min(best, c)
    return best
