"""Preview jobs: the twin's previews run off the event loop, one at a time, each with its
share done, polled over the API and published on the live hub (key ``preview``).

A preview is CPU-bound (the whole autopilot on the virtual tank, a few seconds for a 100 s
run, docs/TWIN.md). It runs in one worker thread, so two previews never share the station's
two cores with the link thread; a preview asked for while others wait is queued, at most
:data:`MAX_QUEUED` of them, and a newer preview of the same run replaces a queued older one.
The twin keeps each preview within its computing-time budget: a preview past it ends as
failed, with how far it got.
"""

from __future__ import annotations

import itertools
import threading
import time
from collections import OrderedDict
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

from shared.config import ModelProfile, RunConfig, Tank
from shared.twin import Prediction
from shore.live.hub import LiveHub
from shore.twin.ports import Twin

#: Previews waiting at most (beyond the one running); more are refused (503, in words).
MAX_QUEUED = 4
#: Finished jobs kept for polling (the oldest forgotten first).
KEEP_DONE = 32


class JobStatus(StrEnum):
    QUEUED = "queued"
    RUNNING = "running"
    DONE = "done"
    FAILED = "failed"
    REPLACED = "replaced"


class PreviewBusy(RuntimeError):  # noqa: N818 (says what it is: the queue is busy)
    """Too many previews wait already."""


@dataclass
class PreviewJob:
    """One preview: its run, settings, status, share done and result."""

    id: int
    run_id: int
    settings: RunConfig
    status: JobStatus = JobStatus.QUEUED
    fraction: float = 0.0
    prediction: Prediction | None = None
    error: str | None = None
    created_mono_s: float = field(default_factory=time.monotonic)
    done: threading.Event = field(default_factory=threading.Event)

    def summary(self) -> dict[str, Any]:
        """The job as the live hub carries it (no series)."""
        return {
            "job_id": self.id,
            "run_id": self.run_id,
            "status": self.status.value,
            "percent": round(100.0 * self.fraction, 1),
            "error": self.error,
            "warnings": self.prediction.warnings if self.prediction is not None else None,
        }


class PreviewJobs:
    """The station's preview queue (module docstring)."""

    def __init__(self, twin: Twin, hub: LiveHub | None = None) -> None:
        self.twin = twin
        self.hub = hub
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="twin-preview")
        self._lock = threading.Lock()
        self._jobs: OrderedDict[int, PreviewJob] = OrderedDict()
        self._ids = itertools.count(1)

    def submit(self, run_id: int, profile: ModelProfile, tank: Tank, run: RunConfig) -> PreviewJob:
        """Queue a preview of ``run`` (already checked). Raises :class:`PreviewBusy`."""
        with self._lock:
            waiting = [j for j in self._jobs.values() if j.status is JobStatus.QUEUED]
            for old in waiting:
                if old.run_id == run_id:  # a newer setpoint: the older preview is moot
                    old.status = JobStatus.REPLACED
                    old.error = "replaced by a newer preview of the same run"
                    old.done.set()
            if sum(1 for j in waiting if j.status is JobStatus.QUEUED) >= MAX_QUEUED:
                raise PreviewBusy(
                    f"{MAX_QUEUED} previews are waiting already; ask again when one has finished"
                )
            job = PreviewJob(next(self._ids), run_id, run)
            self._jobs[job.id] = job
            self._forget_old()
        self._pool.submit(self._work, job, profile, tank)  # the job carries the outcome
        self._publish(job)
        return job

    def _forget_old(self) -> None:
        finished = [j.id for j in self._jobs.values() if j.done.is_set()]
        for job_id in finished[: max(0, len(finished) - KEEP_DONE)]:
            del self._jobs[job_id]

    def _work(self, job: PreviewJob, profile: ModelProfile, tank: Tank) -> None:
        if job.status is JobStatus.REPLACED:
            return
        job.status = JobStatus.RUNNING
        self._publish(job)
        last = [0.0]

        def progress(fraction: float) -> None:
            job.fraction = fraction
            if fraction - last[0] >= 0.05 or fraction >= 1.0:
                last[0] = fraction
                self._publish(job)

        try:
            job.prediction = self.twin.preview(profile, tank, job.settings, progress)
            job.status, job.fraction = JobStatus.DONE, 1.0
        except Exception as exc:  # the job says why; the station goes on
            job.status, job.error = JobStatus.FAILED, f"the preview failed: {exc}"
        finally:
            job.done.set()
            self._publish(job)

    def _publish(self, job: PreviewJob) -> None:
        if self.hub is not None:
            self.hub.publish("preview", job.summary())

    def get(self, job_id: int) -> PreviewJob | None:
        with self._lock:
            return self._jobs.get(job_id)

    def latest(self, run_id: int) -> PreviewJob | None:
        """The newest preview of ``run_id`` that was not replaced."""
        with self._lock:
            for job in reversed(self._jobs.values()):
                if job.run_id == run_id and job.status is not JobStatus.REPLACED:
                    return job
        return None

    def latest_done(self, run_id: int) -> PreviewJob | None:
        """The newest finished, successful preview of ``run_id``."""
        with self._lock:
            for job in reversed(self._jobs.values()):
                if job.run_id == run_id and job.status is JobStatus.DONE:
                    return job
        return None

    def close(self) -> None:
        """Drop what waits; let the running preview finish."""
        self._pool.shutdown(wait=True, cancel_futures=True)
