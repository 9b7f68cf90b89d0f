"""Cancel running experiments over and over through the real HTTP app and a local Ray: does the coordinator live?

Each round submits a 64-map PIBT experiment (the tests' tiny config), waits until 1 to 6
of its maps are stored (so the cancel lands while tasks finish), cancels it and waits
for it to end. Ray 2.61's ray.cancel of a task finishing at that moment ended the
process with exit code 1 ("Tried to complete task that was not pending"); the
coordinator now stops jobs without it (services/_task_window.py). Prints one line per
round and, at the end, the rounds survived with the time taken.
"""

import argparse
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO), str(REPO / "tests")]

from fastapi.testclient import TestClient  # noqa: E402

from api import create_app  # noqa: E402
from services import Settings  # noqa: E402
from tiny_config import tiny_config  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=150)
    args = parser.parse_args()
    settings = Settings(data_dir=Path(tempfile.mkdtemp(prefix="qdm-stress-")), solver_dir=REPO / "solvers" / "build" / "bin",
                        num_cpus=2)  # fmt: skip
    began = time.monotonic()
    with TestClient(create_app(settings)) as client:
        for number in range(args.rounds):
            experiment = client.post("/experiments", json=tiny_config(name=f"cancel-{number}", evaluations=64)).json()["id"]
            url = f"/experiments/{experiment}"
            while client.get(url).json()["evaluations_done"] < 1 + number % 6:
                time.sleep(0.05)
            client.post(f"{url}/cancel")
            while (status := client.get(url).json()["status"]) not in ("cancelled", "done", "failed"):
                time.sleep(0.1)
            print(f"round {number}: {status}", flush=True)
    print(f"survived {args.rounds} rounds in {time.monotonic() - began:.0f} s")


if __name__ == "__main__":
    main()
