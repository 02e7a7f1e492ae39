"""Blender's progress indicator (wm.progress_*) for long operators."""


class WindowProgress:
    """A context manager over the window manager's progress bar, from 0 to `total`: call it as
    the pipeline's progress(stage, fraction) callback, or step() once per item of work."""

    def __init__(self, context, total: int = 100):
        self.wm, self.total, self.done = context.window_manager, max(int(total), 1), 0

    def __enter__(self):
        self.wm.progress_begin(0, self.total)
        return self

    def __call__(self, stage, fraction):
        self.wm.progress_update(int(round(self.total * fraction)))

    def step(self):
        self.done += 1
        self.wm.progress_update(self.done)

    def __exit__(self, *exc):
        self.wm.progress_end()
        return False
