"""An Optuna study kept in a journal file, resumable and refused when it holds another search: one
opening for every search that keeps its trials on disk (``optimize``'s designs, ``tune``'s cueing).

The journal is Optuna's ``JournalStorage`` over a ``JournalFileBackend`` (an append-only log: a
killed run loses at most the trial it was in). The study inside carries the search's ``fingerprint``
(a hash of everything that decides its trials) as a user attribute; resuming checks it, so a journal is
never continued with other inputs.

Its writes are serialised by an ``flock(2)`` on ``FILE.flock`` (:class:`KernelLock`), not by Optuna's
default symbolic-link lock: the kernel releases an flock when its holder dies, whereas a symbolic link
left by a run killed mid-write made the next run wait Optuna's 30 s grace period before breaking it."""

from __future__ import annotations

import os
import threading
from pathlib import Path
from typing import Any

__all__ = ["KernelLock", "open_journal_study"]


class KernelLock:
    """A journal's write lock for Optuna's ``JournalFileBackend(lock_obj=...)``: an exclusive
    ``flock(2)`` on ``path + ".flock"``, taken on a descriptor of its own per acquisition (so threads
    and processes exclude each other alike) and released by the kernel when its holder dies: a killed
    run never leaves the journal locked."""

    def __init__(self, path: str) -> None:
        self.path = path + ".flock"
        self._held = threading.local()

    def acquire(self) -> bool:
        import fcntl

        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
        except BaseException:
            os.close(fd)
            raise
        self._held.fd = fd
        return True

    def release(self) -> None:
        import fcntl

        fd = getattr(self._held, "fd", None)
        self._held.fd = None
        if fd is not None:
            fcntl.flock(fd, fcntl.LOCK_UN)
            os.close(fd)


def _reason(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


def open_journal_study(path: Path | None, name: str, fingerprint: str, directions: list[str], sampler: Any,
                       resume: bool, error: type[Exception], what: str, differs: str) -> tuple[Any, bool]:
    """The study ``name`` (in memory when ``path`` is ``None``, else in the journal at ``path``) and
    whether it was resumed. ``error`` is raised, naming the file, for a folder, a journal that holds a
    search and no ``resume``, a file that is not a journal, a journal of something else, and one whose
    fingerprint differs; ``what`` names the search in those messages (``an optimisation``, ``a
    tuning``), ``differs`` says what a different fingerprint means."""
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    if path is None:
        return optuna.create_study(directions=directions, sampler=sampler), False
    if path.is_dir():
        raise error(f"{path}: is a folder; the study is a journal file")
    exists = path.exists() and path.stat().st_size > 0
    if exists and not resume:
        raise error(f"{path}: already holds {what}; pass --resume to continue it, or choose another --study")
    try:
        storage = JournalStorage(JournalFileBackend(str(path), lock_obj=KernelLock(str(path))))
        names = [s.study_name for s in storage.get_all_studies()]
    except OSError as exc:
        raise error(f"{path}: cannot be used as a study journal ({exc.strerror or exc})") from None
    except Exception as exc:  # noqa: BLE001 - a file that is not an Optuna journal
        raise error(f"{path}: is not an Optuna study journal ({_reason(exc)})") from None
    if exists:
        if name not in names:
            raise error(f"{path}: is not a motionbase {what.split(' ', 1)[1]} journal")
        study = optuna.load_study(study_name=name, storage=storage, sampler=sampler)
        if study.user_attrs.get("fingerprint") != fingerprint:
            raise error(f"{path}: holds another {what.split(' ', 1)[1]} ({differs}); resume it with the same "
                        "inputs, or choose another --study")
        return study, True
    study = optuna.create_study(study_name=name, storage=storage, directions=directions, sampler=sampler)
    study.set_user_attr("fingerprint", fingerprint)
    return study, False
