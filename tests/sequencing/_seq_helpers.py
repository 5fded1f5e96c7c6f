"""Shared helpers of the sequencing tests."""


def random_clusters(rng, sizes) -> list[list[int]]:
    """A random partition of nodes 0..sum(sizes)-1 into clusters of the given sizes."""
    perm = rng.permutation(int(sum(sizes)))
    clusters, k = [], 0
    for s in sizes:
        clusters.append([int(v) for v in perm[k:k + s]])
        k += s
    return clusters
