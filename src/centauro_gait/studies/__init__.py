"""Studies at scale: parameter sweeps, random walks and push-recovery maps on Dask.

A study file (:mod:`.study`) names a base scenario and the inputs to vary; :func:`run_study`
(:mod:`.execute`) walks every case as a Dask task (:mod:`.tasks`) and writes one Parquet table
(:mod:`.table`); :mod:`.figures` draws the push-recovery map and heat maps from it. Extra
``sweep``: ``pip install 'centauro-gait[sweep]'`` (dask[distributed], pyarrow).
"""

from __future__ import annotations

from .study import Case, PushSearch, Study, load_study, study_from_text

__all__ = ["Case", "PushSearch", "Study", "load_study", "study_from_text", "run_study"]


def __getattr__(name: str):
    if name == "run_study":  # Dask is imported only when a study runs
        from .execute import run_study

        return run_study
    raise AttributeError(name)
