"""The progress display of a run and its message after Ctrl-C.

The bar counts renders (every render asked of the render cache, found there or made, and every
spectral photograph), out of the plan's count; a count is an estimate on a first run, so the total
is set to what was done when the run ends (:meth:`RunProgress.finish`): the bar always ends at N/N.
"""

from __future__ import annotations

import contextlib
from typing import Any, Iterator

__all__ = ["RunProgress", "SilentProgress", "interrupt_message"]


class SilentProgress:
    """The progress display of a worker: it has no console; the client shows one bar of tasks."""

    total = 0

    def describe(self, text: str) -> None:
        pass

    def advance(self, steps: float = 1.0) -> None:
        pass


class RunProgress:
    """A rich progress display over the named steps (a no-op when disabled)."""

    def __init__(self, total: int, console: Any, enabled: bool) -> None:
        import threading

        self.total = total
        self.console = console
        self.enabled = enabled
        self.completed = 0.0
        self._progress = None
        self._task = None
        # the spectral reference's thread counts its renders beside the twin's (PendingReference)
        self._lock = threading.Lock()

    def __enter__(self) -> "RunProgress":
        if self.enabled:
            from rich.table import Column
            from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                                       TimeElapsedColumn, TimeRemainingColumn)

            # the count and the times first: on a narrow console the description is what gets cut
            fixed = lambda: Column(no_wrap=True, min_width=7)  # noqa: E731 - never cut
            room = max(12, int(getattr(self.console, "width", 80)) - 57)  # what the other columns leave
            self._progress = Progress(MofNCompleteColumn(table_column=Column(no_wrap=True, min_width=9)),
                                      BarColumn(bar_width=24), TimeElapsedColumn(table_column=fixed()),
                                      TextColumn("ETA"), TimeRemainingColumn(table_column=fixed()),
                                      TextColumn("{task.description}", table_column=Column(no_wrap=True, overflow="ellipsis",
                                                                                 max_width=room)),
                                      console=self.console, transient=False)
            self._progress.__enter__()
            self._task = self._progress.add_task("starting", total=self.total)
        return self

    def __exit__(self, *exc: Any) -> None:
        if exc[0] is None:
            self.finish()
        if self._progress is not None:
            self._progress.__exit__(*exc)

    def finish(self) -> None:
        """The run is done: the total becomes what was counted (the bar ends at N/N)."""
        self.total = int(round(self.completed))
        if self._progress is not None:
            self._progress.update(self._task, total=self.total, completed=self.completed)

    def describe(self, text: str) -> None:
        """Show what the run is doing now."""
        if self._progress is not None:
            self._progress.update(self._task, description=text)

    def advance(self, steps: float = 1.0) -> None:
        """Count finished work (a total the count passes grows with it: it was an estimate)."""
        with self._lock:
            self.completed += steps
            if self._progress is not None:
                if self.completed > self.total:
                    self.total = int(round(self.completed))
                    self._progress.update(self._task, total=self.total)
                self._progress.advance(self._task, steps)


@contextlib.contextmanager
def interrupt_message(console: Any, command_hint: str, on_interrupt: Any = None) -> Iterator[None]:
    """Say, after Ctrl-C, that finished renders are cached and how to resume; ``on_interrupt()`` first
    (the runner records what the stopped run asked for, so that the next plan counts its renders)."""
    try:
        yield
    except KeyboardInterrupt:
        if on_interrupt is not None:
            on_interrupt()
        console.print(f"[yellow]interrupted.[/] Finished renders are cached; run `{command_hint}` again to "
                      "resume where it stopped.")
        raise
