"""The Database panel's operator: a whole database batch (``./mimic batch``) run from Blender.

The batch runs in a separate Python process, so that the window stays responsive and nothing
the batch meets can take the artist's scene down with it. The operator watches the batch's
journal (one line per finished item) on a timer, shows the items done in the status bar's
progress and in the header, stops the batch cleanly on Esc (what finished is kept, and the next
run continues from there), and at the end adds the results to the scene: every person's neutral
with their expressions and every clone as shape keys, and the analysis maps as colour
attributes (database_scene.py).

From a script, or in ``blender -b``, the operator runs to the end before it returns.
"""

import os
import signal
import subprocess
import tempfile
import time
from pathlib import Path

import bpy

from . import database_scene
from .operators.batch import (
    BLOCKED,
    FAILED,
    JOURNAL_NAME,
    POOR,
    RECORD_NAME,
    BatchOptions,
    plan_items,
    worker_python,
)
from .operators.database import read_database
from .operators.errors import expected_errors

_ERRORS = expected_errors()
#: How often the window looks at the batch's journal.
POLL_SECONDS = 0.25
#: How long a stopped batch may take to write down what it finished.
STOP_GRACE_SECONDS = 30


class BatchProcess:
    """``mimic batch`` in a child Python, and what its journal says of its progress."""

    def __init__(
        self, database: str, out: str, *, jobs=1, scheduler="", subdivisions=0, figures=True
    ):
        self.out = Path(bpy.path.abspath(out))
        db = read_database(Path(bpy.path.abspath(database)))  # refuses a bad database now
        options = BatchOptions(subdivisions=subdivisions, figures=figures)
        self.total = len(plan_items(db, self.out, options))
        self.journal = self.out / JOURNAL_NAME
        self._skip = _lines(self.journal)
        args = [
            "batch",
            str(db.root),
            "--out",
            str(self.out),
            "--jobs",
            str(jobs),
            "--subdivisions",
            str(subdivisions),
            "--quiet",
            "--accept-poor",
        ]
        if scheduler:
            args += ["--scheduler", scheduler]
        if not figures:
            args.append("--no-figures")
        package = Path(__file__).resolve().parent
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join([str(package.parent), env.get("PYTHONPATH", "")])
        env.setdefault("OPENBLAS_NUM_THREADS", "1")
        self.log = tempfile.TemporaryFile()
        self.process = subprocess.Popen(
            [worker_python(), "-m", f"{package.name}.operators.cli", *args],
            stdout=self.log,
            stderr=subprocess.STDOUT,
            env=env,
            start_new_session=True,  # Blender's own Ctrl-C does not reach it
        )

    def done(self) -> int:
        """Items finished so far in this run."""
        return max(0, _lines(self.journal) - self._skip)

    def poll(self):
        return self.process.poll()

    def stop(self) -> None:
        """Asks the batch to stop (it writes down what it finished), then makes it."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)
            try:
                self.process.wait(STOP_GRACE_SECONDS)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()

    def output(self) -> str:
        self.log.seek(0)
        return self.log.read().decode("utf-8", "replace")


def _lines(path: Path) -> int:
    try:
        with open(path, "rb") as f:
            return sum(1 for _ in f)
    except OSError:
        return 0


def _outcome(batch: BatchProcess, code: int):
    """(report type, message) for a batch that ended with `code`."""
    import json

    try:
        doc = json.loads((batch.out / RECORD_NAME).read_text())
    except (OSError, ValueError):
        tail = batch.output().strip().splitlines()[-1:] or ["no output"]
        return {"ERROR"}, f"The batch failed (exit status {code}): {tail[0]}"
    items = doc["items"]
    bad = [r for r in items if r["status"] in (FAILED, BLOCKED)]
    poor = [r for r in items if r["status"] == POOR]
    c = doc["counts"]
    text = (
        f"Database: {len(items)} items, {c['ran']} computed, {c['up_to_date']} up to date, in "
        f"{doc['seconds']:.0f} s"
    )
    if doc.get("stopped"):
        return {"WARNING"}, text + "; stopped: run it again to continue"
    if bad:
        first = bad[0]["message"].splitlines()[0] if bad[0]["message"] else bad[0]["status"]
        return {"WARNING"}, text + f"; {len(bad)} failed, first {bad[0]['id']}: {first}"
    if poor:
        return {"WARNING"}, text + f"; {len(poor)} fits judged poor (see summary.md)"
    return {"INFO"}, text


class MIMIC_OT_run_batch(bpy.types.Operator):
    """Fit, exchange and analyse every scan of a database folder, resuming where an earlier run
    stopped, and add the people to the scene (Esc stops; what finished is kept)"""

    bl_idname = "mimic.run_batch"
    bl_label = "Run Database"
    bl_options = {"REGISTER", "UNDO"}

    add_to_scene: bpy.props.BoolProperty(
        name="Add to scene", default=True, description="Add the people's heads to the scene"
    )

    @classmethod
    def poll(cls, context):
        s = context.scene.mimic
        if not s.database_path or not s.database_out:
            cls.poll_message_set("Choose the database folder and the output folder")
            return False
        return True

    def _start(self, context):
        s = context.scene.mimic
        try:
            self._batch = BatchProcess(
                s.database_path,
                s.database_out,
                jobs=s.database_jobs,
                scheduler=s.database_scheduler.strip(),
                subdivisions=s.database_subdivisions,
                figures=s.database_figures,
            )
        except _ERRORS as e:
            self.report({"ERROR"}, str(e))
            return False
        return True

    def _finish(self, context, code):
        kind, message = _outcome(self._batch, code)
        if self.add_to_scene and (self._batch.out / RECORD_NAME).exists():
            try:
                people = database_scene.read_results(self._batch.out)
                database_scene.add_to_scene(context, people)
                message += f"; added {len(people)} people to the scene"
            except _ERRORS as e:
                kind, message = {"WARNING"}, message + f"; nothing added to the scene: {e}"
        self.report(kind, message)
        return {"FINISHED"} if kind != {"ERROR"} else {"CANCELLED"}

    def execute(self, context):
        if not self._start(context):
            return {"CANCELLED"}
        wm = context.window_manager
        wm.progress_begin(0, max(self._batch.total, 1))
        try:
            while (code := self._batch.poll()) is None:
                wm.progress_update(self._batch.done())
                time.sleep(POLL_SECONDS)
        except KeyboardInterrupt:
            self._batch.stop()
            code = self._batch.poll()
        finally:
            wm.progress_end()
        return self._finish(context, code)

    def invoke(self, context, event):
        if not self._start(context):
            return {"CANCELLED"}
        wm = context.window_manager
        self._timer = wm.event_timer_add(POLL_SECONDS, window=context.window)
        wm.progress_begin(0, max(self._batch.total, 1))
        wm.modal_handler_add(self)
        self._header(context)
        return {"RUNNING_MODAL"}

    def _header(self, context, text=None):
        if context.area is not None:
            context.area.header_text_set(text)
        if text is None and context.workspace is not None:
            context.workspace.status_text_set(None)
        elif context.workspace is not None:
            context.workspace.status_text_set(text)

    def _end_modal(self, context):
        wm = context.window_manager
        wm.event_timer_remove(self._timer)
        wm.progress_end()
        self._header(context, None)

    def modal(self, context, event):
        if event.type == "ESC":
            self._header(context, "Mimic database: stopping, writing down what finished...")
            self._batch.stop()
            self._end_modal(context)
            return self._finish(context, self._batch.poll())
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        code = self._batch.poll()
        done = self._batch.done()
        context.window_manager.progress_update(done)
        self._header(
            context,
            f"Mimic database: {done}/{self._batch.total} items; Esc stops (finished ones are kept)",
        )
        if code is None:
            return {"PASS_THROUGH"}
        self._end_modal(context)
        return self._finish(context, code)
