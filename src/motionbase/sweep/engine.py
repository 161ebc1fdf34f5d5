"""Running a sweep on Dask: chunks of designs as tasks, rows streamed to a Parquet dataset.

The designs are cut into chunks of consecutive numbers; each chunk is one task
(:func:`~motionbase.sweep.table.evaluate_range` on a worker, the job sent to every worker
once). The client writes each finished chunk as one part file of the dataset
(``part-000042.parquet``, written to a hidden name then renamed, so a part is whole or
absent) next to ``_sweep.json``, which records the job's fingerprint and chunking. A
killed sweep resumes (``resume=True``): the parts present are kept, only the missing
chunks run, and the dataset ends up the same as an uninterrupted run's. A chunk is
written once even if Dask computes it twice (a task rerun after its worker died).

By default the cluster is a ``LocalCluster`` inside this process, one single-threaded
worker per core (the kernels release the GIL, so threads run in parallel); an address
(``tcp://host:8786``) uses an existing cluster of any size instead.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from .table import SweepJob, evaluate_range

__all__ = [
    "SweepError",
    "SweepSummary",
    "run_sweep",
    "read_results",
    "cluster",
    "default_workers",
    "chunks_of",
]

_MANIFEST = "_sweep.json"
#: Designs per task when not given: big enough to hide the task overhead (~1 ms), small
#: enough to balance and to lose little on a worker's death.
MAX_CHUNK = 2000


class SweepError(RuntimeError):
    """A sweep cannot start or finish (the message says why, naming the file or address)."""


@dataclass(frozen=True)
class SweepSummary:
    designs: int
    computed: int
    skipped: int
    chunks: int
    seconds: float
    workers: int
    output: Path
    warm_seconds: float = 0.0   # loading the compiled kernels in every worker first (compiling them cold)

    @property
    def designs_per_s(self) -> float:
        return self.computed / self.seconds if self.seconds > 0 else math.inf


def default_workers() -> int:
    """One worker per core this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def chunks_of(size: int, chunk: int) -> list[tuple[int, int]]:
    return [(a, min(a + chunk, size)) for a in range(0, size, chunk)]


@contextmanager
def cluster(scheduler: str | None = None, workers: int | None = None, timeout: float = 10.0) -> Iterator[Any]:
    """A ``distributed.Client``: on ``scheduler`` (an address), or on a new in-process
    ``LocalCluster`` of ``workers`` single-threaded workers (default one per core)."""
    import dask
    from distributed import Client, LocalCluster

    with dask.config.set({"distributed.admin.system-monitor.gil.enabled": False}), _quiet_dask():
        if scheduler:
            try:
                client = Client(scheduler, timeout=f"{timeout}s")
            except (OSError, TimeoutError) as exc:
                raise SweepError(f"cannot reach the Dask scheduler at {scheduler} ({_reason(exc)})") from None
            try:
                yield client
            finally:
                client.close()
            return
        n = workers or default_workers()
        with (
            LocalCluster(
                n_workers=n,
                threads_per_worker=1,
                processes=False,
                dashboard_address=None,
                scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},  # its health page: any free port
                silence_logs=40,
            ) as local,
            Client(local) as client,
        ):
            yield client


@contextmanager
def _quiet_dask() -> Iterator[None]:
    """Dask's INFO logs (and the tracebacks it logs while a cluster shuts down) are not the
    user's business: errors only, while the cluster runs."""
    import logging

    names = ["distributed"] + [n for n in logging.root.manager.loggerDict if n.startswith("distributed.")]
    before = {n: logging.getLogger(n).level for n in names}
    for n in names:
        logging.getLogger(n).setLevel(logging.ERROR)
    try:
        yield
    finally:
        for n, level in before.items():
            logging.getLogger(n).setLevel(level)


def _reason(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


def _worker_check() -> str:
    import motionbase

    return motionbase.__version__


def _evaluate_chunk(job: SweepJob, index: int, start: int, stop: int) -> tuple[int, pa.Table]:
    return index, evaluate_range(job, start, stop)


def _warm(job: SweepJob) -> None:
    """Load (or, with a cold cache, compile) the kernels in this worker: one design."""
    evaluate_range(job, 0, 1)


def _read_manifest(folder: Path) -> dict | None:
    path = folder / _MANIFEST
    if not path.exists():
        return None
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise SweepError(f"{path}: unreadable sweep record ({_reason(exc)})") from None


def _write_atomic(path: Path, write: Callable[[Path], None]) -> None:
    from ..tables import atomic_output

    with atomic_output(path) as tmp:
        write(tmp)


def _part(folder: Path, index: int) -> Path:
    return folder / f"part-{index:06d}.parquet"


def _prepare(
    output: Path, job: SweepJob, chunk: int | None, resume: bool, workers: int
) -> tuple[dict, set[int]]:
    record = _read_manifest(output) if output.is_dir() else None
    if output.exists() and not output.is_dir():
        raise SweepError(f"{output}: exists and is not a sweep dataset (a folder); choose another --output")
    if record is not None and resume:
        if record.get("fingerprint") != job.fingerprint():
            raise SweepError(
                f"{output}: holds another sweep (its space, base parameters or motions differ); "
                "resume it with the same inputs, or choose another --output"
            )
        if chunk is not None and chunk != record["chunk"]:
            raise SweepError(f"{output}: was cut in chunks of {record['chunk']} designs, not {chunk}")
        done = {i for i in range(record["chunks"]) if _part(output, i).exists()}
        return record, done
    if output.is_dir() and any(output.iterdir()):
        if record is None:
            raise SweepError(f"{output}: is a folder that is not a sweep dataset; choose another --output")
        raise SweepError(
            f"{output}: already holds a sweep; pass --resume to finish it, or choose another --output"
        )
    size = job.space.size
    chunk = chunk or max(1, min(MAX_CHUNK, math.ceil(size / (8 * max(1, workers)))))
    record = {
        "fingerprint": job.fingerprint(),
        "designs": size,
        "chunk": chunk,
        "chunks": math.ceil(size / chunk),
        "keys": list(job.space.keys),
        "motions": list(job.motion_names),
        "samples_per_design": int(job.motions.shape[1]),
        "space": job.space.describe(),
        "complete": False,
    }
    output.mkdir(parents=True, exist_ok=True)
    _write_atomic(output / _MANIFEST, lambda p: p.write_text(json.dumps(record, indent=1)))
    return record, set()


def run_sweep(
    job: SweepJob,
    output: str | Path,
    client: Any,
    chunk: int | None = None,
    resume: bool = False,
    progress: bool | None = None,
    on_chunk: Callable[[int], None] | None = None,
) -> SweepSummary:
    """Run ``job`` on ``client`` (a ``distributed.Client``) into the dataset ``output``.

    ``chunk`` designs per task (default: about eight tasks per worker, at most
    :data:`MAX_CHUNK`); ``resume`` keeps the parts of an interrupted run of the same job;
    ``progress`` shows a bar with designs/s on stderr (default: when stderr is a terminal);
    ``on_chunk(index)`` is called after each part is written (tests use it to interrupt).
    """
    from distributed import as_completed

    output = Path(output)
    workers = max(1, len(client.scheduler_info(n_workers=-1)["workers"]))
    record, done = _prepare(output, job, chunk, resume, workers)
    parts = chunks_of(record["designs"], record["chunk"])
    todo = [(i, a, b) for i, (a, b) in enumerate(parts) if i not in done]
    skipped = sum(parts[i][1] - parts[i][0] for i in done)
    _check_workers(client)
    began = time.perf_counter()
    if todo:  # the kernels load (or compile, into a cold cache) outside the timed run
        try:
            client.run(_warm, job)
        except Exception as exc:
            raise SweepError(f"the workers could not evaluate a design: {_reason(exc)}") from None
    warm = time.perf_counter() - began
    start = time.perf_counter()
    bar = _bar(progress, record["designs"], skipped)
    computed = 0
    try:
        if todo:
            job_f = client.scatter(job, broadcast=True, hash=False)
            futures = [
                client.submit(
                    _evaluate_chunk,
                    job_f,
                    i,
                    a,
                    b,
                    key=f"motionbase-sweep-{job.fingerprint()}-{i}",
                    retries=2,
                )
                for i, a, b in todo
            ]
            written: set[int] = set()
            for future in as_completed(futures):
                try:
                    index, table = future.result()
                except Exception as exc:  # a task that failed after its retries
                    raise SweepError(
                        f"chunk {future.key.rsplit('-', 1)[-1]} failed: {_reason(exc)}"
                    ) from None
                if index in written:  # pragma: no cover - duplicate results are not delivered twice
                    continue
                _write_atomic(_part(output, index), lambda p, t=table: pq.write_table(t, p))
                written.add(index)
                computed += table.num_rows
                bar(table.num_rows)
                future.release()
                if on_chunk is not None:
                    on_chunk(index)
    finally:
        bar(None)
    seconds = time.perf_counter() - start
    record["complete"] = True
    record["seconds_last_run"] = seconds
    _write_atomic(output / _MANIFEST, lambda p: p.write_text(json.dumps(record, indent=1)))
    return SweepSummary(record["designs"], computed, skipped, len(parts), seconds, workers, output, warm)


def _check_workers(client: Any, timeout: float = 30.0) -> None:
    try:
        client.wait_for_workers(1, timeout=timeout)
    except (TimeoutError, OSError):
        raise SweepError(f"the Dask scheduler at {client.scheduler.address} has no workers") from None
    try:
        versions = set(client.run(_worker_check).values())
    except Exception as exc:
        raise SweepError(f"the Dask workers cannot import motionbase ({_reason(exc)})") from None
    import motionbase

    if versions != {motionbase.__version__}:
        raise SweepError(
            f"the Dask workers run motionbase {', '.join(sorted(versions))}, this client "
            f"{motionbase.__version__}; install the same version on every worker"
        )


def _bar(
    progress: bool | None,
    total: int,
    initial: int,
    unit: str = " designs",
    desc: str = "sweep",
    scale: bool = True,
) -> Callable[[int | None], None]:
    if progress is None:
        progress = sys.stderr.isatty()
    if not progress:
        return lambda n: None
    from tqdm import tqdm

    bar = tqdm(
        total=total,
        initial=initial,
        unit=unit,
        unit_scale=scale,
        dynamic_ncols=True,
        desc=desc,
        smoothing=0.1,
    )

    def update(n: int | None) -> None:
        if n is None:
            bar.close()
        else:
            bar.update(n)

    return update


def read_results(path: str | Path, complete: bool = True) -> pa.Table:
    """The rows of a sweep dataset ordered by design number; ``complete`` refuses a dataset
    with chunks missing (an interrupted sweep: finish it with ``resume``)."""
    path = Path(path)
    record = _read_manifest(path) if path.is_dir() else None
    if record is None:
        raise SweepError(f"{path}: not a sweep dataset (no {_MANIFEST})")
    present = [i for i in range(record["chunks"]) if _part(path, i).exists()]
    if complete and len(present) < record["chunks"]:
        raise SweepError(
            f"{path}: {record['chunks'] - len(present)} of {record['chunks']} chunks are missing "
            "(an interrupted sweep; run it again with --resume)"
        )
    if not present:
        raise SweepError(f"{path}: holds no finished chunk yet")
    table = pa.concat_tables([pq.read_table(_part(path, i)) for i in present])
    return table.sort_by("design")
