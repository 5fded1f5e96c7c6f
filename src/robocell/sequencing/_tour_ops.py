"""Array-tour primitives shared by the compiled local searches (``ils`` on nodes, ``large`` on
clusters): a tour is an array ``order`` of items with ``pos[item]`` its position; ``queue`` /
``inq`` / ``qs`` form the don't-look FIFO of items whose tour edges changed."""
from numba import njit


@njit(cache=True)
def reverse(order, pos, i, j):
    """Reverse the tour path from position i forward to position j (circular); the shorter of
    the path and its complement is reversed (same cycle for symmetric costs)."""
    m = order.shape[0]
    ln = (j - i) % m + 1
    if 2 * ln > m:
        i, j = (j + 1) % m, (i - 1) % m
        ln = m - ln
    for _ in range(ln // 2):
        a = order[i]
        b = order[j]
        order[i] = b
        pos[b] = i
        order[j] = a
        pos[a] = j
        i = (i + 1) % m
        j = (j - 1) % m


@njit(cache=True)
def move_segment(order, pos, i, L, pc, rev, tmp):
    """Move the segment at positions i..i+L-1 between positions pc and pc+1 (circular), reversed
    when rev. pc is outside the segment and pc + 1 != i."""
    m = order.shape[0]
    for k in range(L):
        tmp[k] = order[(i + k) % m]
    nf = (pc - (i + L - 1)) % m            # clusters between the segment end and pc (forward)
    nb = m - L - nf                        # clusters from pc+1 back to the segment start
    if nf <= nb:
        # shift the nf clusters after the segment back by L, segment after them
        for k in range(nf):
            src = (i + L + k) % m
            dst = (i + k) % m
            order[dst] = order[src]
            pos[order[dst]] = dst
        base = (i + nf) % m
    else:
        # shift the nb clusters before the segment forward by L, segment before them
        for k in range(nb):
            src = (i - 1 - k) % m
            dst = (i + L - 1 - k) % m
            order[dst] = order[src]
            pos[order[dst]] = dst
        base = (i - nb) % m
    for k in range(L):
        c = tmp[L - 1 - k] if rev else tmp[k]
        q = (base + k) % m
        order[q] = c
        pos[c] = q


@njit(cache=True)
def qpush(c, queue, inq, qs):
    """qs = [head, count]; circular FIFO of items, each at most once."""
    if not inq[c]:
        m = queue.shape[0]
        queue[(qs[0] + qs[1]) % m] = c
        qs[1] += 1
        inq[c] = True


@njit(cache=True)
def swap_adjacent(order, pos, i, lb, lc, tmp):
    """The segment of lb items from position i and the lc items after it swap places (circular):
    ... a | B | C | d ... -> ... a | C | B | d ... (the double-bridge move)."""
    m = order.shape[0]
    for k in range(lc):
        tmp[k] = order[(i + lb + k) % m]
    for k in range(lb):
        tmp[lc + k] = order[(i + k) % m]
    for k in range(lb + lc):
        q = (i + k) % m
        order[q] = tmp[k]
        pos[tmp[k]] = q
