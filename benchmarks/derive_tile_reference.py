"""Derive the paper's `maze` tile reference from the 60 MovingAI maze maps and ship it.

    python benchmarks/derive_tile_reference.py [--mazes ../shared/data/movingai-mazes]
        [--authors ../shared/data/qdmapper-reference/tile-reference-maze.json]

Writes workers/measures/data/tile-reference-maze.json (the recipe of
workers.measures.maze_reference_distribution) and, with --authors, prints its total
variation to the authors' own vector.
"""

import argparse
import hashlib
import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
from mapf import read_map  # noqa: E402
from workers.measures import TileReference, maze_reference_distribution  # noqa: E402

OUTPUT = REPO / "workers" / "measures" / "data" / "tile-reference-maze.json"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mazes", type=Path, default=REPO.parent / "shared" / "data" / "movingai-mazes")
    parser.add_argument("--authors", type=Path, default=None, help="the authors' vector, to compare against")
    args = parser.parse_args()
    paths = sorted(args.mazes.glob("maze512-*.map"))
    if len(paths) != 60:
        raise SystemExit(f"expected the 60 MovingAI maze512-*.map files in {args.mazes}, found {len(paths)}")
    digest = hashlib.sha256()
    for path in paths:
        digest.update(path.read_bytes())
    distribution = maze_reference_distribution([read_map(path) for path in paths])
    provenance = (
        "Derived by benchmarks/derive_tile_reference.py from the 60 MovingAI maze maps "
        f"maze512-{{1,2,4,8,16,32}}-{{0..9}}.map (sha256 of the files in name order: {digest.hexdigest()}): "
        "per map its interior 3x3 pattern frequencies, summed, renormalised, + 1e-12 "
        "(the recipe of the QD-MAPPER authors' maze reference)."
    )
    reference = TileReference("maze", distribution, provenance)
    OUTPUT.write_text(reference.to_json())
    print(f"wrote {OUTPUT.relative_to(REPO)}")
    if args.authors is not None:
        authors = np.asarray(json.loads(args.authors.read_text())["distribution"])
        print(f"total variation to the authors' vector: {0.5 * np.abs(distribution - authors).sum():.3g}, "
              f"largest relative difference of an entry: {np.abs(distribution / authors - 1).max():.3g}")


if __name__ == "__main__":
    main()
