"""The human-likeness study (thesis §4.3.3–4.3.4): a SQLite store, a balanced schedule, a report, and the
routes and page the service mounts. See docs/study.md."""

from packseq.study.create import create_study
from packseq.study.report import build_report, report_from_counts
from packseq.study.schedule import Condition, make_schedule, parse_conditions
from packseq.study.store import Answer, HandOut, StudyInfo, StudyStore

__all__ = [
    "Answer",
    "Condition",
    "HandOut",
    "StudyInfo",
    "StudyStore",
    "build_report",
    "create_study",
    "make_schedule",
    "parse_conditions",
    "report_from_counts",
]
