"""The dashboard: the page at `/`, its static files, and the job list it shows."""

from pathlib import Path

from fastapi import APIRouter
from fastapi.responses import FileResponse
from fastapi.staticfiles import StaticFiles

from api._dependencies import CoordinatorDep

STATIC_DIR = Path(__file__).resolve().parents[1] / "static"
router = APIRouter(tags=["dashboard"])


def static_files() -> StaticFiles:
    """The dashboard's HTML, CSS and JavaScript (no build step, nothing from a CDN)."""
    return StaticFiles(directory=STATIC_DIR)


@router.get("/", include_in_schema=False)
def index() -> FileResponse:
    """The dashboard page."""
    return FileResponse(STATIC_DIR / "index.html", media_type="text/html")


@router.get("/dashboard/validations")
def validations(coordinator: CoordinatorDep) -> list[dict]:
    """Every validation job, newest first: status, progress, maps and algorithms."""
    jobs = []
    for row in coordinator.validation_jobs():
        request = row.request
        maps = [source.get("name") or f"experiment {source.get('experiment_id')} cell {source.get('cell')}" for source in request["maps"]]
        jobs.append({
            "id": row.id, "status": row.status, "error": row.error, "runs_done": row.runs_done,
            "runs_total": row.runs_total, "progress": row.runs_done / row.runs_total if row.runs_total else 0.0,
            "maps": maps, "algorithms": [a["name"] for a in request["algorithms"]],
            "instances": request["instances"], "agents": request["agents"], "created_at": row.created_at.isoformat(),
        })  # fmt: skip
    return jobs
