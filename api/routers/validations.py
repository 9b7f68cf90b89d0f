"""Validation runs: algorithms on K fresh instances (even or far-band) of archive cells or given maps."""

from fastapi import APIRouter, Response, status

from api._dependencies import CoordinatorDep
from api.schemas import DeletedValidationOut, SubmitResponse, ValidationEnvironmentOut, ValidationId, ValidationOut
from services import Coordinator, ValidationRequest, report_csv, report_text

router = APIRouter(prefix="/validations", tags=["validations"])


def _view(coordinator: Coordinator, job_id: int) -> ValidationOut:
    row = coordinator.validation(job_id)
    lines = coordinator.validation_rows(row)
    return ValidationOut(
        id=row.id, status=row.status, error=row.error, runs_done=row.runs_done, runs_total=row.runs_total,
        progress=row.runs_done / row.runs_total if row.runs_total else 0.0, report=lines,
        csv_url=f"/validations/{row.id}/report.csv",
    )  # fmt: skip


@router.post("", response_model=SubmitResponse, status_code=status.HTTP_201_CREATED)
def submit(body: ValidationRequest, coordinator: CoordinatorDep) -> SubmitResponse:
    """Start a validation job (422 names the field and the reason on bad input)."""
    job_id = coordinator.submit_validation(body)
    return SubmitResponse(id=job_id, status="queued", url=f"/validations/{job_id}")


@router.get("/{job_id}", response_model=ValidationOut)
def get_validation(job_id: ValidationId, coordinator: CoordinatorDep) -> ValidationOut:
    """Status, progress and the report (success rate and mean runtime per map and algorithm)."""
    return _view(coordinator, job_id)


@router.get("/{job_id}/report.csv", response_class=Response, responses={200: {"content": {"text/csv": {}}}})
def report_as_csv(job_id: ValidationId, coordinator: CoordinatorDep) -> Response:
    """The report as CSV."""
    return Response(report_csv(coordinator.validation_rows(coordinator.validation(job_id))), media_type="text/csv")


@router.get("/{job_id}/report.txt", response_class=Response, responses={200: {"content": {"text/plain": {}}}})
def report_as_text(job_id: ValidationId, coordinator: CoordinatorDep) -> Response:
    """The report as an aligned text table, then the worker set-ups that made it."""
    row = coordinator.validation(job_id)
    text = report_text(coordinator.validation_rows(row), coordinator.validation_environments(row))
    return Response(text, media_type="text/plain")


@router.get("/{job_id}/environments", response_model=list[ValidationEnvironmentOut])
def get_environments(job_id: ValidationId, coordinator: CoordinatorDep) -> list[ValidationEnvironmentOut]:
    """What made the runs: source, library versions, solver builds and machines of the workers."""
    return [ValidationEnvironmentOut(**entry) for entry in coordinator.validation_environments(coordinator.validation(job_id))]


@router.post("/{job_id}/cancel", response_model=ValidationOut)
def cancel(job_id: ValidationId, coordinator: CoordinatorDep) -> ValidationOut:
    """Cancel a queued or running validation (its runs under way are stopped); a finished one is unchanged."""
    coordinator.cancel_validation(job_id)
    return _view(coordinator, job_id)


@router.delete("/{job_id}", response_model=DeletedValidationOut,
               responses={409: {"description": "the validation is queued or running"}})
def delete(job_id: ValidationId, coordinator: CoordinatorDep) -> DeletedValidationOut:
    """Delete a done, failed or cancelled validation with its report. Its id is not reused."""
    row = coordinator.delete_validation(job_id)
    return DeletedValidationOut(id=row.id, status=row.status, runs_done=row.runs_done, runs_total=row.runs_total)
