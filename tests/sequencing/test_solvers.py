

def test_auto_on_many_clusters_uses_heuristic():
    """Regression: the Held-Karp size estimate must not overflow for large instances."""
    rng = np.random.default_rng(11)
    pts = rng.uniform(0, 100, (120, 2))
    cost = np.rint(np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1)))
    r = solve_tsp(cost, time_limit=2.0)
    assert r.method == "lns" and r.status == Status.FEASIBLE
    assert sorted(r.solution["tour"]) == list(range(120))
