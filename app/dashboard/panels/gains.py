"""The Gains tab: one slider per gain (and per joint for the arm), grouped by equation."""

from __future__ import annotations

import threading
import traceback
from collections.abc import Callable
from concurrent.futures import Future

import viser

from ftsmc.app.dashboard.model.ranges import gain_groups, hint, range_of, spec_of
from ftsmc.app.dashboard.runtime.pools import edit_pool

#: on_gain(name, channel, value): a slider moved (the app ignores it while it applies a preset).
OnGain = Callable[[str, int, float], None]

def _report_error(f: Future) -> None:
    exc = f.exception()
    if exc is not None:  # a bug shows in the log, as viser's pool shows its callbacks' errors
        traceback.print_exception(exc)


class GainsPanel:
    """Sliders labelled with the paper's symbols; ranges stay inside each gain's open interval."""

    def __init__(self, gui: viser.GuiApi, on_gain: OnGain) -> None:
        self._gui = gui
        self._on_gain = on_gain
        self.sliders: dict[tuple[str, int], viser.GuiSliderHandle] = {}
        self._root: viser.GuiFolderHandle | None = None
        self.channels = 0
        # Newest value per slider not yet handed to on_gain, and whether a callback is handing them.
        self._pending: dict[tuple[str, int], float] = {}
        self._pending_lock = threading.Lock()
        self._draining = False

    def build(self, gains: dict[str, list[float]], channels: int) -> None:
        """(Re)create the sliders for ``channels`` joints with the given values."""
        if self._root is not None:
            self._root.remove()
        with self._pending_lock:
            self._pending.clear()  # values of the sliders being replaced
        self.sliders = {}
        self.channels = channels
        with self._gui.add_folder(None) as root:
            self._root = root
            if channels == 1:
                self._groups(gains, 0, None)
            else:
                tabs = self._gui.add_tab_group()
                for c in range(channels):
                    with tabs.add_tab(f"Joint {c + 1}"):
                        self._groups(gains, c, c)

    def _groups(self, gains: dict[str, list[float]], channel: int, joint: int | None) -> None:
        for title, eq, names in gain_groups():
            with self._gui.add_folder(f"{title} {eq}".strip()):
                for name in names:
                    self.sliders[(name, channel)] = self._slider(name, channel, gains[name][channel], joint)

    def _slider(self, name: str, channel: int, value: float, joint: int | None) -> viser.GuiSliderHandle:
        r = range_of(name).widened(value)
        spec = spec_of(name)
        handle = self._gui.add_slider(spec.symbol, min=r.lo, max=r.hi, step=r.step, initial_value=float(value),
                                      hint=hint(spec, joint))

        @handle.on_update
        async def _(_: viser.GuiEvent) -> None:
            # A coroutine runs on viser's event loop, in message order, and is never queued on its
            # thread pool; the handle holds exactly this message's value here.
            self._moved(name, channel, float(handle.value))

        return handle

    def _moved(self, name: str, channel: int, value: float) -> None:
        """Store the newest value per slider and make sure one task hands the stored values on.

        viser runs a plain callback once per message on a thread pool that also builds the GUI of
        a tab that connects. A tab sending 100 values a second (a script, or ten tabs at the
        browser's 20) filled that queue faster than it drained, and a new tab waited behind it.
        So the slider callback is a coroutine that only stores its value; the edit (validation,
        bounds, a simulation request: under a millisecond) runs on :func:`edit_pool`, at most one
        task per tab, and a burst collapses to its newest value.
        """
        with self._pending_lock:
            self._pending[(name, channel)] = value
            if self._draining:
                return
            self._draining = True
        edit_pool().submit(self._drain).add_done_callback(_report_error)

    def _drain(self) -> None:
        try:
            while True:
                with self._pending_lock:
                    if not self._pending:
                        self._draining = False
                        return
                    batch, self._pending = self._pending, {}
                for (n, c), v in batch.items():
                    self._on_gain(n, c, v)
        except BaseException:
            with self._pending_lock:
                self._draining = False
            raise

    def set_values(self, gains: dict[str, list[float]]) -> None:
        """Show new values (a preset); widens a slider whose range does not hold the value."""
        for (name, c), h in self.sliders.items():
            v = float(gains[name][c])
            r = range_of(name).widened(v)
            if h.min != r.lo:
                h.min = r.lo
            if h.max != r.hi:
                h.max = r.hi
            h.value = v  # type: ignore[misc]  # viser's value setter, which mypy misses
