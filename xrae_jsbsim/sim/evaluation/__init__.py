"""The evaluation layer: what a run measured, built once from its record.

:mod:`.metrics` (one function per quantity) and :mod:`.stability` (the
sampled-data certificate of the loop flown) give the figures;
:mod:`.summary_types` types them (:class:`RunSummary`, versioned);
:mod:`.summary` composes them from the loop's output (:class:`RunOutput`)
into the summary a :class:`RunResult` is constructed with; :mod:`.schema`
derives the JSON Schema of ``summary.json`` and checks campaign metric
paths against it; :mod:`.claims` judges the paper's claims on the results.
The layer reads the record, the scenario and the counters, and never
imports the runner or the loop (a contract in pyproject.toml).
"""

from xrae_jsbsim.sim.evaluation.result import RunOutput, RunResult
from xrae_jsbsim.sim.evaluation.summary_types import SCHEMA_VERSION, RunSummary, SummaryError

__all__ = ["SCHEMA_VERSION", "RunOutput", "RunResult", "RunSummary", "SummaryError"]
