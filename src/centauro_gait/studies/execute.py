"""Run a study on Dask: an embedded LocalCluster, or an existing cluster by its address.

:func:`run_study` submits one task per walk (walks studies; physics studies: one closed-loop
MuJoCo walk per task, :func:`.physics.physics_row`) or the dependent probe tasks of
every push search (push studies, :func:`.tasks.push_probe`: the tasks of round r take the
results of rounds < r as arguments, so the scheduler runs a round once the previous one is
done; ``physics_push`` studies: the same with closed-loop probes, after one task per case that
walks it undisturbed to read its named gait instants, :func:`_gait_instants`), collects the
rows as they complete, shows a progress bar on stderr and writes the
table (:class:`.table.TableWriter`: every second and at the end, each write atomic). On an
interrupt (KeyboardInterrupt) the rows already done, collected or finished on the cluster, are
written before it propagates; ``resume=True`` then skips every row present in the table.

A task whose worker dies is run again on another worker by the scheduler (up to
``distributed.scheduler.allowed-failures`` times) and ``retries`` more times on an error
escaping it; one still failing is reported in :attr:`StudyResult.lost`, without a row (the
table holds results only; ``--resume`` runs it again).
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import sys
import time
import uuid
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from ..exceptions import ParameterError, RunFileError, ScenarioError
from . import table as tbl
from .physics import instants_row, physics_row
from .study import PUSH_KINDS, Study
from .tasks import (
    ProbeResult,
    Search,
    WalkSpec,
    case_spec,
    push_probe,
    reference_spec,
    walk_row,
)


@dataclass(frozen=True)
class StudyResult:
    """What a study run did.

    Attributes:
        path: The table written.
        rows: Rows in the table at the end.
        computed: Walks run by this call.
        reused: Rows of the table kept from before (``resume``).
        lost: Task keys that could not be run (worker lost beyond the allowed failures).
        wall_s: Wall time of the run (s), the cluster's start included.
        workers: Workers of the cluster at the start.
    """

    path: Path
    rows: int
    computed: int
    reused: int
    lost: tuple[str, ...]
    wall_s: float
    workers: int


def run_study(
    study: Study,
    client=None,
    out: Path | str = ".",
    workers: int | None = None,
    resume: bool = False,
    scheduler: str | None = None,
    retries: int = 2,
    progress: bool = True,
) -> StudyResult:
    """Run ``study`` and write ``out/study.parquet``.

    Args:
        study: A study (:func:`.study.load_study`).
        client: A ``distributed.Client`` to use (left open); else one is made.
        out: Output directory (created).
        workers: Worker processes of the embedded LocalCluster (default: the cores).
        resume: Keep the rows of an existing table of the same study and run only the others.
        scheduler: Address of an existing Dask scheduler (``tcp://host:port``).
        retries: Extra tries of a task whose error escaped it.
        progress: A progress bar on stderr.

    Raises:
        ParameterError: ``workers`` with ``scheduler``, a table present without ``resume``,
            or a scheduler that cannot be reached.
        RunFileError: the table to resume is unreadable or of another study.
    """
    from .. import __version__
    from ..runs.manifest import run_lock

    t0 = time.perf_counter()
    if workers is not None and (scheduler is not None or client is not None):
        raise ParameterError("--workers sizes the embedded cluster; with --scheduler it is unused")
    if workers is not None and workers < 1:
        raise ParameterError(f"--workers must be >= 1, got {workers}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    path = tbl.table_path(out)
    with run_lock(out):
        old = _existing(path, study, resume)
        writer = tbl.TableWriter(path, tbl.metadata(study, __version__), old)
        with _client(client, scheduler, workers) as cl:
            n_workers = len(cl.scheduler_info()["workers"])
            walked = 0
            if study.kind not in PUSH_KINDS:
                futures = _submit_walks(cl, study, writer.keys, retries)
            else:
                instants: dict[int, dict[str, float]] = {}
                if any(isinstance(t, str) for t in study.search.instants):
                    instants, walked = _gait_instants(cl, study, writer, retries, progress)
                futures = _submit_push(cl, study, old, retries, instants)
            computed, lost = _collect(futures, writer, progress)
            computed += walked
    return StudyResult(
        path, len(writer.rows), computed, len(old), tuple(lost), time.perf_counter() - t0, n_workers
    )


def _existing(path: Path, study: Study, resume: bool) -> list[dict]:
    """The rows to keep: those of the table when resuming (checked to be this study's)."""
    if not path.exists():
        return []
    if not resume:
        raise ParameterError(f"{path} exists: --resume completes it, or choose another --out")
    rows, meta = tbl.read_rows(path)
    if meta.get("study_sha256") != study.sha256:
        raise RunFileError(
            path,
            f"holds the rows of another study ({meta.get('study_name')!r}, sha256 "
            f"{meta.get('study_sha256', '?')[:12]}); resume it with the same study file",
        )
    if study.kind not in PUSH_KINDS:
        keys = {case_spec(c, study.kind, study.metrics).key for c in study.cases}
        foreign = [r["key"] for r in rows if r["key"] not in keys]
        if foreign:
            raise RunFileError(path, f"{len(foreign)} row(s) not of this study, e.g. {foreign[0]}")
    return rows


@contextlib.contextmanager
def _client(client, scheduler: str | None, workers: int | None) -> Iterator:
    """The client to use: the given one, one of ``scheduler``, or of an embedded LocalCluster."""
    from distributed import Client, LocalCluster

    if client is not None:
        yield client
        return
    if scheduler is not None:
        try:
            cl = Client(scheduler, timeout="15s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise ParameterError(f"--scheduler {scheduler}: cannot connect: {exc}") from None
        with cl:
            yield cl
        return
    n = workers or os.cpu_count() or 1
    with (
        LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",  # any free port: never "8787 in use" warnings
            silence_logs=logging.CRITICAL,  # no worker tracebacks at shutdown
        ) as cluster,
        Client(cluster) as cl,
    ):
        yield cl


def _check_unique(keys: list[str], what: list[str], study: Study) -> None:
    seen: dict[str, str] = {}
    for k, w in zip(keys, what, strict=True):
        if k in seen:
            raise ScenarioError(
                f"{study.source}: {seen[k]} and {w} are the same walk (same inputs)"
            )
        seen[k] = w


def _submit_walks(cl, study: Study, done: set[str], retries: int) -> list:
    specs: list[WalkSpec] = [case_spec(c, study.kind, study.metrics) for c in study.cases]
    _check_unique([s.key for s in specs], [f"case {s.index}" for s in specs], study)
    token = uuid.uuid4().hex[:8]
    task, prefix = (physics_row, "physics") if study.kind == "physics" else (walk_row, "walk")
    return [
        cl.submit(task, s, key=f"{prefix}-{s.key}-{token}", retries=retries)
        for s in specs
        if s.key not in done
    ]


def searches(study: Study, instants: dict[int, dict[str, float]] | None = None) -> list[Search]:
    """The push searches of a push study: case × instant × direction; a named instant is the
    time ``instants[case index][name]`` (s, :func:`_gait_instants`)."""
    cfg = study.search
    out: list[Search] = []
    for case in study.cases:
        for t in cfg.instants:
            name = t if isinstance(t, str) else None
            at = instants[case.index][t] if name else t
            for a in cfg.directions:
                out.append(Search(len(out), case, at, a, cfg, study.kind, name))
    return out


def _gait_instants(
    cl, study: Study, writer: tbl.TableWriter, retries: int, progress: bool
) -> tuple[dict[int, dict[str, float]], int]:
    """({case index: {instant name: t (s)}}, walks run): the named instants of every case,
    read from the stance flags of its undisturbed closed-loop walk (a row of the table, one
    task per case, :func:`.physics.instants_row`; taken from the table when resuming).

    Raises:
        ParameterError: a case's undisturbed walk fell or gives no instants (its row, with
            the reason, is in the table).
    """
    specs = [reference_spec(c, study.search, study.kind) for c in study.cases]
    token = uuid.uuid4().hex[:8]
    futures = [
        cl.submit(
            instants_row, s, study.search.after, key=f"instants-{s.key}-{token}", retries=retries
        )
        for s in specs
        if s.key not in writer.keys
    ]
    computed, lost = _collect(futures, writer, progress)
    rows = {r["key"]: r for r in writer.rows}
    out = {}
    for s in specs:
        r = rows.get(s.key)
        if r is None or r.get("gait_instants") is None:
            why = f"{r['exit_class']}: {r['reason']}" if r is not None else "; ".join(lost)
            raise ParameterError(
                f"{study.source}: case {s.index} (planner {s.planner}): its undisturbed walk "
                f"gives no gait instants to push at ({why})"
            )
        out[s.index] = json.loads(r["gait_instants"])
    return out, computed


def _submit_push(
    cl, study: Study, old: list[dict], retries: int, instants: dict | None = None
) -> list:
    found = searches(study, instants)
    _check_unique([s.key for s in found], [f"search {s.index}" for s in found], study)
    by_search: dict[str, dict] = {}
    for r in old:
        if r["search_key"] is not None:  # (the undisturbed walks of named instants)
            by_search.setdefault(r["search_key"], {})[r["key"]] = r
    token = uuid.uuid4().hex[:8]
    futures = []
    for s in found:
        done = by_search.get(s.key, {})
        previous: list = []
        for r in range(s.config.rounds):
            this = [
                cl.submit(
                    push_probe,
                    s,
                    r,
                    i,
                    done,
                    *previous,
                    key=f"probe-{s.key}-{r}-{i}-{token}",
                    retries=retries,
                )
                for i in range(s.config.probes)
            ]
            previous = previous + this
        futures += previous
    return futures


def _collect(futures: list, writer: tbl.TableWriter, progress: bool) -> tuple[int, list[str]]:
    """Add the rows of ``futures`` as they complete; (walks computed, keys lost)."""
    from distributed import as_completed
    from tqdm import tqdm

    computed, lost, seen = 0, [], set()

    def take(fut) -> None:
        nonlocal computed
        seen.add(fut.key)
        try:
            res = fut.result()
        except Exception as exc:  # noqa: BLE001 (KilledWorker, a cancelled task: lost, said)
            lost.append(f"{fut.key}: {type(exc).__name__}: {exc}")
            return
        if isinstance(res, ProbeResult):
            if res.reused:
                return
            res = res.row
        if res is not None:
            writer.add(res)
            computed += 1

    bar = tqdm(total=len(futures), unit="task", file=sys.stderr, disable=not progress, desc="sweep")
    try:
        for fut in as_completed(futures):
            take(fut)
            bar.update()
    except BaseException:  # an interrupt: keep every row already done, then stop
        for fut in futures:
            if fut.key not in seen and fut.status == "finished":
                take(fut)
        for fut in futures:
            fut.cancel()
        raise
    finally:
        bar.close()
        writer.flush()
    return computed, lost
