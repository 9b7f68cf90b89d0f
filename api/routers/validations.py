"""Validation runs: algorithms on K fresh even instances of archive cells or given maps."""

from fastapi import APIRouter, HTTPException, Request, Response, status

from api.schemas import SubmitResponse, ValidationLineOut, ValidationOut
from services import ConfigProblem, Coordinator, NotFoundError, ValidationRequest, report_csv, report_text

router = APIRouter(prefix="/validations", tags=["validations"])


def _coordinator(request: Request) -> Coordinator:
    return request.app.state.coordinator


def _view(coordinator: Coordinator, job_id: int) -> ValidationOut:
    try:
        row = coordinator.validation(job_id)
    except NotFoundError as error:
        raise HTTPException(status.HTTP_404_NOT_FOUND, str(error)) from error
    lines = [ValidationLineOut(**line.__dict__) for line in coordinator.validation_rows(row)]
    return ValidationOut(
        id=row.id, status=row.status, error=row.error, runs_done=row.runs_done, runs_total=row.runs_total,
        progress=row.runs_done / row.runs_total if row.runs_total else 0.0, report=lines,
        csv_url=f"/validations/{row.id}/report.csv",
    )  # fmt: skip


@router.post("", response_model=SubmitResponse, status_code=status.HTTP_201_CREATED)
def submit(body: ValidationRequest, request: Request) -> SubmitResponse:
    """Start a validation job (422 names the field and the reason on bad input)."""
    try:
        job_id = _coordinator(request).submit_validation(body)
    except ConfigProblem as problem:
        detail = [{"loc": ["body", *problem.location], "msg": problem.reason, "type": "value_error"}]
        raise HTTPException(status.HTTP_422_UNPROCESSABLE_CONTENT, detail) from problem
    return SubmitResponse(id=job_id, status="queued", url=f"/validations/{job_id}")


@router.get("/{job_id}", response_model=ValidationOut)
def get_validation(job_id: int, request: Request) -> ValidationOut:
    """Status, progress and the report (success rate and mean runtime per map and algorithm)."""
    return _view(_coordinator(request), job_id)


@router.get("/{job_id}/report.csv", response_class=Response, responses={200: {"content": {"text/csv": {}}}})
def report_as_csv(job_id: int, request: Request) -> Response:
    """The report as CSV."""
    coordinator = _coordinator(request)
    _view(coordinator, job_id)
    return Response(report_csv(coordinator.validation_rows(coordinator.validation(job_id))), media_type="text/csv")


@router.get("/{job_id}/report.txt", response_class=Response, responses={200: {"content": {"text/plain": {}}}})
def report_as_text(job_id: int, request: Request) -> Response:
    """The report as an aligned text table."""
    coordinator = _coordinator(request)
    _view(coordinator, job_id)
    return Response(report_text(coordinator.validation_rows(coordinator.validation(job_id))), media_type="text/plain")
