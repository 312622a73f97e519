"""Learners side by side on the swing: hyperparameters, jobs, a cached sweep, table and curves."""

from nac_robot.comparison.hyperparameters import LEARNERS, ROWS, hyperparameters
from nac_robot.comparison.jobs import build_compare_learner, compare_jobs, run_job
from nac_robot.comparison.run import CompareConfig, CompareResult, run_compare
from nac_robot.comparison.sweep import Job, JobResult, SweepReport, job_key, run_sweep
from nac_robot.comparison.table import (
    LearnerCurves,
    collect_curves,
    plot_curves,
    summarise,
    table_markdown,
)

__all__ = [
    "ROWS",
    "LEARNERS",
    "CompareConfig",
    "CompareResult",
    "Job",
    "JobResult",
    "LearnerCurves",
    "SweepReport",
    "build_compare_learner",
    "collect_curves",
    "compare_jobs",
    "hyperparameters",
    "job_key",
    "plot_curves",
    "run_compare",
    "run_job",
    "run_sweep",
    "summarise",
    "table_markdown",
]
