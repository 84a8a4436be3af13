"""ftnav.experiments: paper and thesis reproductions, batches and suites."""

from ftnav.lazy import lazy_exports

_EXPORTS = {
    "reproduce_paper": "ftnav.experiments.paper",
    "run_paper_suite": "ftnav.experiments.paper",
    "reproduce_thesis": "ftnav.experiments.thesis",
    "run_batch": "ftnav.experiments.batch",
    "make_jobs": "ftnav.experiments.batch",
    "summarize": "ftnav.experiments.batch",
    "suite_worlds": "ftnav.experiments.suites",
    "PAPER_SCENARIOS": "ftnav.experiments.suites",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
