"""One render at a time, in a worker process, with a queue, progress and cancel.

The studio's server never imports ``bpy``: insertions run in one spawned worker
process that imported the pipelines (and Blender) once at start, so a preview
pays no start-up. Jobs wait in a FIFO queue; the worker reports Cycles'
samples as they are path-traced (``sunlit.render.on_samples``); cancelling a
running job ends the worker (its insertion writes its outputs all or none,
so nothing half-written stays) and starts a fresh one. At most ``max_queued``
jobs wait (:class:`QueueFull` beyond).
"""
from __future__ import annotations

import contextlib
import itertools
import multiprocessing as mp
import queue
import threading
import time
import warnings
from dataclasses import dataclass, field

#: Job states, in order.
STATES = ("queued", "running", "done", "error", "cancelled")
#: The most jobs waiting behind the running one.
MAX_QUEUED = 8


class QueueFull(Exception):
    """A job submitted while ``max_queued`` jobs wait."""


def run_insertion(method: str, request):
    """What a job does: the method's pipeline on an :class:`~sunlit.options.InsertRequest`
    (the same call as ``sunlit insert``); method "demo" renders the demo scene folder
    (``request`` = (folder, long side)) where Blender is, in the worker."""
    if method == "demo":
        from sunlit.studio.demo import render_demo_folder
        return render_demo_folder(*request)
    from sunlit import run_insertion as run
    return run(request, method)


def worker_main(conn, warm: bool = True):    # pragma: no cover - runs in the child process
    """The worker's loop: ``(job_id, method, request, argv)`` in (``argv``: the `sunlit insert` line the
    record's ``run`` names, called as "studio"), ``("progress", id, done, total)``,
    ``("done", id, record, warnings)`` or ``("error", id, message)`` out; ``None`` ends it."""
    from sunlit import render
    from sunlit.errors import SunlitError
    from sunlit.io.run_record import command_line
    if warm:                        # the pipelines and Blender loaded before the first job
        from sunlit.pipelines import outdoor, projective  # noqa: F401
        with contextlib.suppress(ImportError):   # said by the first job, as the CLI says it
            from sunlit.render.cycles import scene  # noqa: F401  (bpy and the scene assembly)
    conn.send(("ready", None))
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):      # the server is gone
            return
        if msg is None:
            return
        job_id, method, request, argv = msg

        def progress(done, total, job_id=job_id):
            conn.send(("progress", job_id, done, total))
        try:
            called = command_line(argv, called_as="studio") if argv else contextlib.nullcontext()
            with warnings.catch_warnings(record=True) as caught, render.on_samples(progress), called:
                warnings.simplefilter("always")
                record = run_insertion(method, request)
            conn.send(("done", job_id, record, sorted({str(w.message) for w in caught
                                                       if "use_nodes" not in str(w.message)})))
        except SunlitError as exc:
            conn.send(("error", job_id, str(exc)))
        except Exception as exc:     # a bug: said in one line, the server stays up
            conn.send(("error", job_id, f"internal error ({type(exc).__name__}: {exc})"))


@dataclass
class Job:
    id: str
    kind: str                      # "preview" or "final"
    method: str
    request: object
    argv: list | None = None       # the `sunlit insert` line of the request (the record's run)
    state: str = "queued"
    done: int = 0                  # samples path-traced
    total: int = 0
    submitted: float = field(default_factory=time.time)
    started: float | None = None
    finished: float | None = None
    record: dict | None = None
    error: str | None = None
    warnings: list = field(default_factory=list)
    cancel_requested: bool = False
    finished_event: threading.Event = field(default_factory=threading.Event)

    def eta_s(self) -> float | None:
        """Seconds left, from the samples done so far (None before the first)."""
        if self.state != "running" or not self.done or not self.total or self.started is None:
            return None
        return (time.time() - self.started) * (self.total - self.done) / self.done

    def to_json(self) -> dict:
        return {"id": self.id, "kind": self.kind, "state": self.state, "samples_done": self.done,
                "samples_total": self.total, "eta_s": self.eta_s(), "error": self.error,
                "warnings": self.warnings, "seconds": None if self.started is None else
                round((self.finished or time.time()) - self.started, 3)}


class RenderQueue:
    """The studio's single render worker and its FIFO queue.

    ``submit`` returns a :class:`Job` at once; ``wait`` blocks until it ends;
    ``cancel`` removes a queued job or ends the running one (the worker is
    restarted). ``target`` is the worker's entry point (tests give a stand-in);
    ``max_queued``: the most jobs waiting (the running one aside)."""

    def __init__(self, target=worker_main, start_timeout: float = 120.0, max_queued: int = MAX_QUEUED):
        self._target = target
        self.max_queued = max_queued
        self._ctx = mp.get_context("spawn")      # a fresh interpreter: Blender is never forked
        self._jobs: dict = {}
        self._queue: queue.Queue = queue.Queue()
        self._ids = itertools.count(1)
        self._lock = threading.Lock()
        self._conn = self._proc = None
        self._start_timeout = start_timeout
        self._closed = False
        self._thread = threading.Thread(target=self._run, name="sunlit-studio-renders", daemon=True)
        self._thread.start()

    # -- the worker process ------------------------------------------------
    def _start_worker(self):
        parent, child = self._ctx.Pipe()
        from sunlit.parallel import clean_path, spawned_entry
        proc = self._ctx.Process(target=spawned_entry, args=(clean_path(), self._target, child), daemon=True,
                                 name="sunlit-studio-worker")
        proc.start()
        child.close()
        if not parent.poll(self._start_timeout):
            proc.kill()
            raise RuntimeError("the render worker did not start")
        parent.recv()                                # "ready"
        self._conn, self._proc = parent, proc

    def _stop_worker(self, idle: bool = False):
        """End the worker: asked to (``idle``, between jobs), else SIGTERM (its insertion
        removes its temporaries and writes nothing)."""
        if self._proc is not None and idle:
            with contextlib.suppress(OSError, EOFError):
                self._conn.send(None)
            self._proc.join(5)
        if self._proc is not None:
            self._proc.terminate()
            self._proc.join(10)
            if self._proc.is_alive():
                self._proc.kill()
                self._proc.join()
        self._conn = self._proc = None

    # -- jobs --------------------------------------------------------------
    def waiting(self) -> int:
        """How many jobs are queued (not yet running)."""
        return sum(1 for j in list(self._jobs.values()) if j.state == "queued")

    def submit(self, kind: str, method: str, request, argv=None) -> Job:
        """Queue a job (``argv``: the command line it equals, recorded as its run); :class:`QueueFull`
        when ``max_queued`` jobs wait already."""
        with self._lock:
            if self.waiting() >= self.max_queued:
                raise QueueFull(f"{self.max_queued} renders wait already")
            job = Job(id=f"{next(self._ids)}", kind=kind, method=method, request=request, argv=argv)
            self._jobs[job.id] = job
        self._queue.put(job)
        return job

    def get(self, job_id: str) -> Job | None:
        return self._jobs.get(job_id)

    def position(self, job: Job) -> int:
        """How many jobs run or wait before ``job``."""
        return sum(1 for j in self._jobs.values()
                   if j.state in ("queued", "running") and int(j.id) < int(job.id))

    def wait(self, job: Job, timeout: float | None = None) -> Job:
        job.finished_event.wait(timeout)
        return job

    def cancel(self, job_id: str) -> Job | None:
        job = self._jobs.get(job_id)
        if job is not None and job.state in ("queued", "running"):
            job.cancel_requested = True
            if job.state == "queued":
                self._finish(job, "cancelled")
        return job

    def _finish(self, job: Job, state: str, **kw):
        for k, v in kw.items():
            setattr(job, k, v)
        job.state, job.finished = state, time.time()
        job.finished_event.set()

    def _run(self):
        while not self._closed:
            job = self._queue.get()
            if job is None:
                break
            if job.state != "queued":
                continue
            try:
                if self._proc is None or not self._proc.is_alive():
                    self._start_worker()
            except Exception as exc:
                self._finish(job, "error", error=f"the render worker could not start ({type(exc).__name__}: {exc})")
                continue
            job.state, job.started = "running", time.time()
            self._conn.send((job.id, job.method, job.request, job.argv))
            self._follow(job)

    def _follow(self, job: Job):
        while True:
            if job.cancel_requested:
                self._stop_worker()
                self._finish(job, "cancelled")
                return
            try:
                ready = self._conn.poll(0.1)
                msg = self._conn.recv() if ready else None
            except (EOFError, OSError):
                self._stop_worker()
                self._finish(job, "error", error="the render worker ended unexpectedly; try again")
                return
            if msg is None:
                continue
            kind = msg[0]
            if kind == "progress":
                job.done, job.total = msg[2], msg[3]
            elif kind == "done":
                self._finish(job, "done", record=msg[2], warnings=msg[3])
                return
            elif kind == "error":
                self._finish(job, "error", error=msg[2])
                return

    def close(self):
        """End the worker and the queue's thread (queued jobs are cancelled)."""
        self._closed = True
        for job in list(self._jobs.values()):
            if job.state == "queued":
                self._finish(job, "cancelled")
            elif job.state == "running":
                job.cancel_requested = True
        self._queue.put(None)
        self._thread.join(15)
        self._stop_worker(idle=True)


__all__ = ["MAX_QUEUED", "STATES", "Job", "QueueFull", "RenderQueue", "run_insertion", "worker_main"]
