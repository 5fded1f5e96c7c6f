"""Certified checks of whole motions (all their straight pieces), for zones and verification."""
from __future__ import annotations

from dataclasses import dataclass

from robocell.geometry.continuous import DEFAULT_TOL


@dataclass(frozen=True)
class MotionPairCheck:
    """free: the two motions keep the clearance for ALL relative timings (every pair of path
    points); witness: (piece_a, s_a, piece_b, s_b) of a violation (s within the piece), else None;
    num_queries: distance queries; num_piece_pairs: piece pairs checked."""
    free: bool
    witness: tuple | None
    num_queries: int
    num_piece_pairs: int


def check_motion_pair(world, motion_a, motion_b, clearance: float | None = None, data=None, *,
                      tol: float = DEFAULT_TOL) -> MotionPairCheck:
    """Certify two Motions against each other for all relative timings: every pair of pieces of
    their executed paths (Motion.segments()), with the clearance raised by both chord margins."""
    c = world.clearance_robot if clearance is None else float(clearance)
    c += motion_a.chord_margin + motion_b.chord_margin
    queries = pairs = 0
    for ia, (qa0, qa1) in enumerate(motion_a.segments() or [(motion_a.q_start, motion_a.q_start)]):
        for ib, (qb0, qb1) in enumerate(motion_b.segments() or [(motion_b.q_start, motion_b.q_start)]):
            r = world.check_segment_pair(motion_a.robot, qa0, qa1, motion_b.robot, qb0, qb1, c, data,
                                         tol=tol)
            queries += r.num_queries
            pairs += 1
            if not r.free:
                return MotionPairCheck(False, (ia, r.witness[0], ib, r.witness[1]), queries, pairs)
    return MotionPairCheck(True, None, queries, pairs)
