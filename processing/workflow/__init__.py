"""``process_survey``, campaigns, Dask tasks and the papermill report."""

from ._campaign import (
    INDEX_NAME,
    SURVEY_SUFFIXES,
    expand_surveys,
    process_campaign,
)
from ._pipeline import ProcessResult, process_survey
from ._report import (
    AUTO,
    REPORT_NOTEBOOK,
    REPORT_PARAMETERS,
    ReportPlan,
    plan_report,
    process,
    report_parameters,
    run_report,
)
from ._tasks import (
    LOCAL_SCHEDULERS,
    map_tasks,
)

__all__ = [
    "ProcessResult",
    "process_survey",
    "SURVEY_SUFFIXES",
    "INDEX_NAME",
    "expand_surveys",
    "process_campaign",
    "LOCAL_SCHEDULERS",
    "map_tasks",
    "AUTO",
    "REPORT_NOTEBOOK",
    "REPORT_PARAMETERS",
    "ReportPlan",
    "plan_report",
    "process",
    "report_parameters",
    "run_report",
]
