"""``process_survey``, campaigns, Dask tasks and the papermill report."""

from ._campaign import (
    INDEX_NAME,
    SURVEY_SUFFIXES,
    expand_surveys,
    process_campaign,
)
from ._coverage_step import coverage_inputs, run_coverage
from ._fit_lag import fitted_channel
from ._herringbone import LatencyComparison, latency_comparison
from ._latency import correct_with_latency, estimate_record, survey_lag_estimate
from ._pipeline import ProcessResult, field_qc, process_survey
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
from ._sensor_offsets import channel_positions
from ._targets import survey_targets
from ._tasks import (
    LOCAL_SCHEDULERS,
    map_tasks,
)

__all__ = [
    "ProcessResult",
    "field_qc",
    "process_survey",
    "channel_positions",
    "coverage_inputs",
    "run_coverage",
    "fitted_channel",
    "survey_targets",
    "LatencyComparison",
    "latency_comparison",
    "correct_with_latency",
    "estimate_record",
    "survey_lag_estimate",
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
