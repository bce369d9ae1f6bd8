"""Configuration space of the disc robot on a grid: free cells, exact line of sight, A* paths.

A cell is *free* when its centre lies in the room (inside the boundary, outside every
obstacle) at a distance of at least ``radius + cell * sqrt(2) / 2`` from every wall and
obstacle edge. Then every point of a free cell is at least ``radius`` from every edge, so a
straight move that only crosses free cells (checked by an exact grid traversal) keeps the
robot's whole disc in free space: the planner is conservative by construction.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

#: planning grid resolution in metres
CELL_M = 0.1


@dataclass(frozen=True)
class FreeSpace:
    """The planning grid of one room.

    Attributes
    ----------
    free : ndarray of shape (ny, nx), bool
        Free cells of the largest connected free region (the one the robot is placed in).
    cells : ndarray of shape (n_free,), int64
        Flat indices (``row * nx + col``) of those cells.
    x0, y0 : float
        South-west corner of the grid (the boundary's bounding box).
    cell : float
        Cell size in metres.
    """

    free: np.ndarray
    cells: np.ndarray
    x0: float
    y0: float
    cell: float

    def centres(self) -> np.ndarray:
        """Centres of the free cells, shape (n_free, 2)."""
        ny, nx = self.free.shape
        r, c = np.divmod(self.cells, nx)
        return np.column_stack([self.x0 + (c + 0.5) * self.cell, self.y0 + (r + 0.5) * self.cell])


def free_space(segments: np.ndarray, radius: float, cell: float = CELL_M) -> FreeSpace:
    """Build the planning grid of a room from its edges.

    Parameters
    ----------
    segments : ndarray of shape (n_segments, 4)
        Boundary and obstacle edges (the even-odd rule over all of them gives the free area).
    radius : float
        Robot radius in metres.
    cell : float
        Grid resolution in metres.
    """
    x0, y0 = float(np.min(segments[:, [0, 2]])), float(np.min(segments[:, [1, 3]]))
    nx = int(np.ceil((np.max(segments[:, [0, 2]]) - x0) / cell))
    ny = int(np.ceil((np.max(segments[:, [1, 3]]) - y0) / cell))
    free = _free_grid(segments, x0, y0, cell, nx, ny, radius + cell * np.sqrt(0.5))
    largest = _largest_component(free)
    return FreeSpace(largest, np.flatnonzero(largest.ravel()), x0, y0, cell)


@numba.njit(cache=True)
def _free_grid(segs, x0, y0, h, nx, ny, clearance):
    free = np.zeros((ny, nx), dtype=np.bool_)
    xs = np.empty(len(segs))
    for i in range(ny):  # scanline even-odd fill of cell centres
        yc = y0 + (i + 0.5) * h
        n = 0
        for s in range(len(segs)):
            ay, by = segs[s, 1], segs[s, 3]
            if (ay > yc) != (by > yc):
                xs[n] = segs[s, 0] + (yc - ay) * (segs[s, 2] - segs[s, 0]) / (by - ay)
                n += 1
        xs_sorted = np.sort(xs[:n])
        for k in range(0, n - 1, 2):
            j0 = max(0, int(np.ceil((xs_sorted[k] - x0) / h - 0.5)))
            j1 = min(nx - 1, int(np.floor((xs_sorted[k + 1] - x0) / h - 0.5)))
            for j in range(j0, j1 + 1):
                free[i, j] = True
    c2 = clearance * clearance
    for s in range(len(segs)):  # clear the band within `clearance` of each edge
        ax, ay, bx, by = segs[s, 0], segs[s, 1], segs[s, 2], segs[s, 3]
        dx, dy = bx - ax, by - ay
        dd = dx * dx + dy * dy
        j0 = max(0, int(np.floor((min(ax, bx) - clearance - x0) / h)))
        j1 = min(nx - 1, int(np.ceil((max(ax, bx) + clearance - x0) / h)))
        i0 = max(0, int(np.floor((min(ay, by) - clearance - y0) / h)))
        i1 = min(ny - 1, int(np.ceil((max(ay, by) + clearance - y0) / h)))
        for i in range(i0, i1 + 1):
            py = y0 + (i + 0.5) * h
            for j in range(j0, j1 + 1):
                if not free[i, j]:
                    continue
                px = x0 + (j + 0.5) * h
                t = ((px - ax) * dx + (py - ay) * dy) / dd
                t = min(1.0, max(0.0, t))
                ex, ey = px - (ax + t * dx), py - (ay + t * dy)
                if ex * ex + ey * ey < c2:
                    free[i, j] = False
    return free


@numba.njit(cache=True)
def _largest_component(free):
    ny, nx = free.shape
    label = np.zeros(ny * nx, dtype=np.int64)
    queue = np.empty(ny * nx, dtype=np.int64)
    best, best_size, current = 0, 0, 0
    for start in range(ny * nx):
        if not free.ravel()[start] or label[start] != 0:
            continue
        current += 1
        label[start] = current
        head, tail = 0, 1
        queue[0] = start
        while head < tail:
            c = queue[head]
            head += 1
            i, j = c // nx, c % nx
            for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                a, b = i + di, j + dj
                if 0 <= a < ny and 0 <= b < nx:
                    n = a * nx + b
                    if free[a, b] and label[n] == 0:
                        label[n] = current
                        queue[tail] = n
                        tail += 1
        if tail > best_size:
            best, best_size = current, tail
    out = np.zeros((ny, nx), dtype=np.bool_)
    if best > 0:
        out.ravel()[:] = label == best
    return out


@numba.njit(cache=True)
def _free_at(free, i, j):
    ny, nx = free.shape
    return 0 <= i < ny and 0 <= j < nx and free[i, j]


@numba.njit(cache=True)
def line_of_sight(free, x0, y0, h, ax, ay, bx, by) -> bool:
    """True if the straight move a -> b crosses only free cells (exact grid traversal).

    Where the line passes through a cell corner, both side cells must be free too.
    """
    gx0, gy0 = (ax - x0) / h, (ay - y0) / h
    gx1, gy1 = (bx - x0) / h, (by - y0) / h
    j, i = int(np.floor(gx0)), int(np.floor(gy0))
    if not _free_at(free, i, j):
        return False
    dx, dy = gx1 - gx0, gy1 - gy0
    sx = 1 if dx > 0 else -1
    sy = 1 if dy > 0 else -1
    tdx = 1.0 / abs(dx) if dx != 0 else np.inf
    tdy = 1.0 / abs(dy) if dy != 0 else np.inf
    tmx = ((j + 1 - gx0) if dx > 0 else (gx0 - j)) * tdx if dx != 0 else np.inf
    tmy = ((i + 1 - gy0) if dy > 0 else (gy0 - i)) * tdy if dy != 0 else np.inf
    eps = 1e-9
    while min(tmx, tmy) <= 1.0:
        if tmx < tmy - eps:
            j += sx
            tmx += tdx
        elif tmy < tmx - eps:
            i += sy
            tmy += tdy
        else:  # through a corner: the two side cells are touched as well
            if not _free_at(free, i, j + sx) or not _free_at(free, i + sy, j):
                return False
            j += sx
            i += sy
            tmx += tdx
            tmy += tdy
        if not _free_at(free, i, j):
            return False
    return True


@numba.njit(cache=True)
def _heap_push(hf, hi, n, f, idx):
    k = n
    hf[k] = f
    hi[k] = idx
    while k > 0:
        p = (k - 1) // 2
        if hf[p] <= hf[k]:
            break
        hf[p], hf[k] = hf[k], hf[p]
        hi[p], hi[k] = hi[k], hi[p]
        k = p
    return n + 1


@numba.njit(cache=True)
def _heap_pop(hf, hi, n):
    idx = hi[0]
    n -= 1
    hf[0], hi[0] = hf[n], hi[n]
    k = 0
    while True:
        a, b, m = 2 * k + 1, 2 * k + 2, k
        if a < n and hf[a] < hf[m]:
            m = a
        if b < n and hf[b] < hf[m]:
            m = b
        if m == k:
            break
        hf[m], hf[k] = hf[k], hf[m]
        hi[m], hi[k] = hi[k], hi[m]
        k = m
    return idx, n


#: A* heuristic weight: > 1 trades path optimality (restored by string pulling) for speed
ASTAR_WEIGHT = 2.0


@numba.njit(cache=True)
def astar_workspace(free):
    """Scratch arrays for :func:`astar` on this grid (reuse them across calls)."""
    n_cells = free.size
    return (np.empty(n_cells), np.empty(n_cells, dtype=np.int64), np.empty(n_cells, dtype=np.bool_),
            np.empty(8 * n_cells + 1), np.empty(8 * n_cells + 1, dtype=np.int64))


@numba.njit(cache=True)
def astar(free, start, goal, work):
    """A short 8-connected cell path (diagonal steps only between two free side cells).

    Weighted A* (heuristic x ``ASTAR_WEIGHT``): the path is valid, near-shortest.

    Parameters
    ----------
    free : ndarray of shape (ny, nx), bool
    start, goal : int
        Flat cell indices.
    work : tuple
        From :func:`astar_workspace`.

    Returns
    -------
    ndarray of int64
        Flat cell indices from start to goal; empty if unreachable.
    """
    ny, nx = free.shape
    g, parent, closed, hf, hi = work
    g[:] = np.inf
    closed[:] = False
    gi, gj = goal // nx, goal % nx
    g[start] = 0.0
    parent[start] = start
    n = _heap_push(hf, hi, 0, 0.0, start)
    r2 = np.sqrt(2.0)
    while n > 0:
        c, n = _heap_pop(hf, hi, n)
        if closed[c]:
            continue
        closed[c] = True
        if c == goal:
            break
        i, j = c // nx, c % nx
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                if di == 0 and dj == 0:
                    continue
                a, b = i + di, j + dj
                if not _free_at(free, a, b):
                    continue
                if di != 0 and dj != 0 and not (free[i, b] and free[a, j]):
                    continue
                m = a * nx + b
                cost = g[c] + (r2 if di != 0 and dj != 0 else 1.0)
                if cost < g[m]:
                    g[m] = cost
                    parent[m] = c
                    hx, hy = abs(b - gj), abs(a - gi)
                    heur = max(hx, hy) + (r2 - 1.0) * min(hx, hy)
                    n = _heap_push(hf, hi, n, cost + ASTAR_WEIGHT * heur, m)
    if not closed[goal]:
        return np.empty(0, dtype=np.int64)
    length = 1
    c = goal
    while c != start:
        c = parent[c]
        length += 1
    path = np.empty(length, dtype=np.int64)
    c = goal
    for k in range(length - 1, -1, -1):
        path[k] = c
        c = parent[c]
    return path


@numba.njit(cache=True)
def plan(free, x0, y0, h, ax, ay, bx, by, work):
    """A collision-free polyline from point a to point b (both in free cells).

    Straight if in line of sight, else the A* cell path shortened by greedy string pulling
    (each vertex jumps to the farthest path point still in line of sight).

    ``work`` is an :func:`astar_workspace` of the grid.

    Returns
    -------
    ndarray of shape (n_vertices, 2)
        Starts at a, ends at b; only a and b if the straight move is free; empty if unreachable.
    """
    if line_of_sight(free, x0, y0, h, ax, ay, bx, by):
        out = np.empty((2, 2))
        out[0, 0], out[0, 1], out[1, 0], out[1, 1] = ax, ay, bx, by
        return out
    nx = free.shape[1]
    start = int(np.floor((ay - y0) / h)) * nx + int(np.floor((ax - x0) / h))
    goal = int(np.floor((by - y0) / h)) * nx + int(np.floor((bx - x0) / h))
    cells = astar(free, start, goal, work)
    if len(cells) == 0:
        return np.empty((0, 2))
    m = len(cells)
    pts = np.empty((m, 2))
    for k in range(m):
        pts[k, 0] = x0 + (cells[k] % nx + 0.5) * h
        pts[k, 1] = y0 + (cells[k] // nx + 0.5) * h
    pts[0, 0], pts[0, 1], pts[m - 1, 0], pts[m - 1, 1] = ax, ay, bx, by
    keep = np.empty(m, dtype=np.int64)
    keep[0] = 0
    nk, cur = 1, 0
    while cur < m - 1:
        nxt = cur + 1
        while nxt + 1 < m and line_of_sight(free, x0, y0, h, pts[cur, 0], pts[cur, 1], pts[nxt + 1, 0], pts[nxt + 1, 1]):
            nxt += 1
        keep[nk] = nxt
        nk += 1
        cur = nxt
    return pts[keep[:nk]].copy()
