"""Long native calls off Blender's UI thread: a worker thread, a modal timer, a progress bar.

The pieces, from the bottom:

* :class:`Job` runs ``work(progress)`` (a native call that takes ``progress=mend.Progress()``)
  either synchronously (:meth:`Job.run`) or in a ``threading.Thread`` (:meth:`Job.start`). It
  keeps the result or the exception; :meth:`Job.cancel` asks the native call to stop (it then
  raises ``mend.Cancelled`` in the worker, which the job records). No bpy here.
* :class:`ModalDriver` is what a modal operator does on each event: it owns the job, the
  window-manager timer and the progress bar, and turns events into "keep running" or a final
  outcome. It only talks to the window manager it is given, so tests drive it with a fake one.
* :class:`JobOperator` is the mixin for the operators (detect, fill): ``invoke`` starts the
  modal run when there is a window, ``execute`` runs the same job synchronously (background
  mode, scripts, redo). Subclasses implement :meth:`JobOperator.prepare` (main thread: copy
  inputs to numpy, return the work function) and :meth:`JobOperator.finish` (main thread,
  only after success: write the results).

The rule that makes cancel and failure safe: the worker only ever sees numpy copies, and Blender
data is written by ``finish`` on the main thread after the worker succeeded. A cancelled or
failed run therefore leaves the object exactly as it was.
"""

from __future__ import annotations

import threading
import time

from . import api

#: Seconds between two polls of a running job.
POLL_INTERVAL = 0.1


def new_progress():
    """A fresh ``mend.Progress`` for one job (tests replace this to cancel runs up front)."""
    return api.Progress()


class Job:
    """One native call with its progress, run synchronously or on a worker thread.

    ``work`` is called as ``work(progress)`` and returns the result. After the job is done,
    exactly one of :attr:`result` / :attr:`error` is meaningful; :attr:`cancelled` tells a
    ``mend.Cancelled`` apart from a failure.
    """

    def __init__(self, work, progress=None):
        self.work = work
        self.progress = progress if progress is not None else new_progress()
        self.result = None
        self.error: BaseException | None = None
        self.seconds = 0.0
        self._thread: threading.Thread | None = None
        self._done = threading.Event()

    # -- running

    def _run(self):
        started = time.perf_counter()
        try:
            self.result = self.work(self.progress)
        except BaseException as error:  # noqa: BLE001  (handed back to the main thread)
            self.error = error
        finally:
            self.seconds = time.perf_counter() - started
            self._done.set()

    def run(self):
        """Run on the calling thread; returns self."""
        self._run()
        return self

    def start(self):
        """Run on a daemon worker thread; returns self at once."""
        self._thread = threading.Thread(target=self._run, name="mend-job", daemon=True)
        self._thread.start()
        return self

    def cancel(self):
        """Ask the native call to stop (it raises mend.Cancelled at its next check)."""
        self.progress.cancel()

    def wait(self, timeout=None) -> bool:
        """Block until the job is done (or timeout seconds); True when done."""
        return self._done.wait(timeout)

    # -- state

    @property
    def done(self) -> bool:
        return self._done.is_set()

    @property
    def cancelled(self) -> bool:
        return self.done and isinstance(self.error, api.Cancelled)

    @property
    def failed(self) -> bool:
        return self.done and self.error is not None and not self.cancelled

    @property
    def succeeded(self) -> bool:
        return self.done and self.error is None

    def fraction(self, expected_stages: int) -> float:
        """How far the job is, in [0, 1), from the stages started and the current percent.

        The number of stages a call goes through is only known roughly (``expected_stages``);
        the bar never reaches 1 before the job is done.
        """
        started = max(self.progress.stages_started, 1)
        percent = min(max(self.progress.percent, 0), 100)
        total = max(expected_stages, started)
        return min((started - 1 + percent / 100.0) / total, 0.999)

    def status(self) -> str:
        stage = self.progress.stage
        return f"{stage} {self.progress.percent}%" if stage else "starting"


class ModalDriver:
    """Runs a :class:`Job` under a modal operator: timer, progress bar, Esc.

    ``window_manager`` is ``context.window_manager`` (or any object with event_timer_add,
    event_timer_remove, progress_begin, progress_update, progress_end). :meth:`step` is called
    with each event type; it returns "RUNNING" while the job runs and then "FINISHED",
    "CANCELLED" or "FAILED" once, after the timer and the progress bar are gone.
    """

    PROGRESS_STEPS = 1000

    def __init__(self, job: Job, window_manager, window, expected_stages: int = 1, on_status=None):
        self.job = job
        self.window_manager = window_manager
        self.window = window
        self.expected_stages = expected_stages
        self.on_status = on_status  # called with a status text (None when done)
        self.timer = None
        self.cancel_requested = False

    def start(self):
        self.window_manager.progress_begin(0, self.PROGRESS_STEPS)
        self.timer = self.window_manager.event_timer_add(POLL_INTERVAL, window=self.window)
        self.job.start()

    def step(self, event_type: str) -> str:
        if event_type == "ESC" and not self.cancel_requested:
            self.cancel_requested = True
            self.job.cancel()
        if not self.job.done:
            if event_type == "TIMER":
                self.window_manager.progress_update(int(self.job.fraction(self.expected_stages) * self.PROGRESS_STEPS))
                if self.on_status is not None:
                    prefix = "Cancelling: " if self.cancel_requested else ""
                    self.on_status(f"{prefix}{self.job.status()} (Esc to cancel)")
            return "RUNNING"
        self.stop()
        if self.job.cancelled or (self.cancel_requested and self.job.error is not None):
            return "CANCELLED"
        return "FAILED" if self.job.error is not None else "FINISHED"

    def stop(self):
        """Remove the timer and the progress bar (idempotent). Cancels a job still running."""
        if self.timer is not None:
            self.window_manager.event_timer_remove(self.timer)
            self.timer = None
            self.window_manager.progress_end()
            if self.on_status is not None:
                self.on_status(None)
        if not self.job.done:
            self.job.cancel()


class JobOperator:
    """Mixin for operators whose native call runs as a :class:`Job`.

    Subclasses define:

    * ``prepare(self, context)`` -> ``work`` (a function of the progress) or None after a
      report. Main thread; reads Blender data, copies everything the work needs.
    * ``finish(self, context, result, seconds)`` -> an operator return set. Main thread, only
      after success: writes Blender data and reports.
    * ``expected_stages``: roughly how many progress stages the call has (for the bar).
    * ``job_name``: used in messages ("Detection cancelled").
    """

    expected_stages = 1
    job_name = "Job"

    # -- synchronous path (background mode, scripts, F9 redo)

    def execute(self, context):
        work = self.prepare(context)
        if work is None:
            return {"CANCELLED"}
        job = Job(work).run()
        return self._conclude(context, job)

    # -- modal path

    def invoke(self, context, event):
        if context.window is None or _background():
            return self.execute(context)
        work = self.prepare(context)
        if work is None:
            return {"CANCELLED"}
        workspace = context.workspace

        def on_status(text):
            if workspace is not None:
                workspace.status_text_set(text)

        self._driver = ModalDriver(Job(work), context.window_manager, context.window, self.expected_stages, on_status)
        self._driver.start()
        context.window_manager.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        state = self._driver.step(event.type)
        if state == "RUNNING":
            # Esc is ours, and so is undo (it would swap the data under the running job);
            # everything else (navigation, other tools) passes through.
            undo = event.type == "Z" and (event.ctrl or event.oskey)
            return {"RUNNING_MODAL"} if event.type == "ESC" or undo else {"PASS_THROUGH"}
        return self._conclude(context, self._driver.job)

    def cancel(self, context):  # Blender calls this when the modal operator is aborted
        driver = getattr(self, "_driver", None)
        if driver is not None:
            driver.stop()

    # -- shared ending

    def _conclude(self, context, job: Job):
        if job.cancelled:
            self.report({"WARNING"}, f"{self.job_name} cancelled after {job.seconds:.1f} s; nothing was changed")
            return {"CANCELLED"}
        if job.error is not None:
            self.report({"ERROR"}, f"{self.job_name} failed: {describe_error(job.error)}")
            return {"CANCELLED"}
        try:
            return self.finish(context, job.result, job.seconds)
        except (ValueError, RuntimeError) as error:
            self.report({"ERROR"}, f"{self.job_name}: results not written: {describe_error(error)}")
            return {"CANCELLED"}


def describe_error(error: BaseException) -> str:
    text = str(error) or type(error).__name__
    return text if isinstance(error, (ValueError, RuntimeError, OSError)) else f"{type(error).__name__}: {text}"


def _background() -> bool:
    import bpy  # only when an operator runs

    return bpy.app.background
