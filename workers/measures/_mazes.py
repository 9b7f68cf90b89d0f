"""Perfect-maze maps like the MovingAI maze512 set: corridors of width w, walls 1 cell thick."""

import numpy as np

# Probability of extending the newest cell in the growing-tree algorithm (otherwise a
# random open cell). 1.0 is a depth-first backtracker (few dead ends), 0.0 is Prim-like.
# 0.88 reproduces the MovingAI maze512 cell-degree mix: dead ends 18.6 %, corridors
# 63.8 %, T-junctions 16.5 %, crossings 1.1 % (measured on maze512-1-0 .. -16-3).
NEWEST_BIAS = 0.88
# Probability of an east-west step when both kinds are open; 0.55 brings the tile-pattern
# total variation to the MovingAI set from 0.032 (0.5) down to 0.013.
HORIZONTAL_BIAS = 0.55


def perfect_maze_edges(cells: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A random spanning tree of the cells x cells grid (growing-tree algorithm).

    Returns
    -------
    east, south : np.ndarray
        Boolean arrays of shape (cells, cells - 1) and (cells - 1, cells): True where the
        passage from cell (r, c) to (r, c + 1), resp. (r + 1, c), is open.
    """
    east = np.zeros((cells, max(cells - 1, 0)), dtype=bool)
    south = np.zeros((max(cells - 1, 0), cells), dtype=bool)
    visited = bytearray(cells * cells)
    first = int(rng.integers(cells * cells))
    visited[first] = 1
    active = [first]
    # Pre-drawn uniforms keep the inner loop free of generator calls.
    draws = iter(rng.random(8 * cells * cells + 16).tolist())
    while active:
        k = len(active) - 1 if next(draws) < NEWEST_BIAS else int(next(draws) * len(active))
        cell = active[k]
        r, c = divmod(cell, cells)
        across = []
        along = []
        if c + 1 < cells and not visited[cell + 1]:
            across.append(cell + 1)
        if c > 0 and not visited[cell - 1]:
            across.append(cell - 1)
        if r + 1 < cells and not visited[cell + cells]:
            along.append(cell + cells)
        if r > 0 and not visited[cell - cells]:
            along.append(cell - cells)
        if not across and not along:
            active[k] = active[-1]
            active.pop()
            continue
        if across and along:
            # Favour east-west steps: the MovingAI mazes open 55 % of their east-west
            # walls but 45 % of their north-south ones.
            options = across if next(draws) < HORIZONTAL_BIAS else along
        else:
            options = across or along
        nxt = options[int(next(draws) * len(options))]
        visited[nxt] = 1
        active.append(nxt)
        lo, hi = min(cell, nxt), max(cell, nxt)
        if hi - lo == 1:
            east[divmod(lo, cells)] = True
        else:
            south[divmod(lo, cells)] = True
    return east, south


def generate_maze(size: int, corridor_width: int, rng: np.random.Generator) -> np.ndarray:
    """A size x size perfect maze in the layout of MovingAI's maze512-<w>-<i>.map.

    Walls are one cell thick on the lines r, c = 0 (mod w + 1), so the top row and the
    left column are wall; the maze is cut at ``size``, so the bottom and right edges end
    in (possibly truncated) corridors, as in the MovingAI files. Every wall segment
    between two neighbouring corridor cells is either whole or fully open.

    Parameters
    ----------
    size : int
        Height and width of the map.
    corridor_width : int
        Corridor width w >= 1.
    rng : np.random.Generator

    Returns
    -------
    np.ndarray
        Boolean obstacle array (size, size).
    """
    if corridor_width < 1 or size < corridor_width + 1:
        raise ValueError(f"need corridor_width >= 1 and size > corridor_width, got {corridor_width}, {size}")
    period = corridor_width + 1
    cells = -(-(size - 1) // period)
    east, south = perfect_maze_edges(cells, rng)
    full = cells * period + 1
    walls = np.ones((full, full), dtype=bool)
    for r in range(cells):
        for dr in range(corridor_width):
            row = 1 + r * period + dr
            walls[row, 1:full] = False
            walls[row, period::period] = True
            # Open passages east of cell (r, c) remove the wall column between them.
            walls[row, (np.flatnonzero(east[r]) + 1) * period] = False
    for r in range(cells - 1):
        row = (r + 1) * period
        for c in np.flatnonzero(south[r]):
            walls[row, 1 + c * period : 1 + c * period + corridor_width] = False
    return walls[:size, :size].copy()
