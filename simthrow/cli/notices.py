"""One-line notices on stderr for waits the user would otherwise sit through in silence.

The solver's kernels are numba functions compiled on first use and cached on disk
(``cache=True``): the first run after an install or a change of the kernels' source compiles them,
which takes several seconds, and later runs load them from the cache in milliseconds. Rather than
guess from the cache files whether a compilation will happen, :func:`compile_notice` listens to
numba's own ``numba:compile`` event, which numba raises only when it really compiles (not when it
loads from the cache), and prints one line the first time it fires for a simthrow function.
"""

from __future__ import annotations

import contextlib
import sys

COMPILE_MESSAGE = "simthrow: compiling the solver's numba kernels (first run only; later runs load them from the cache)"


@contextlib.contextmanager
def compile_notice(stream=None, message: str = COMPILE_MESSAGE):
    """Within the block, print ``message`` on ``stream`` (default stderr) once, when numba starts
    compiling a simthrow function. Does nothing if numba cannot be imported."""
    try:
        from numba.core import event
    except ImportError:
        yield
        return

    class Notice(event.Listener):
        printed = False

        def on_start(self, ev):
            dispatcher = (ev.data or {}).get("dispatcher")
            module = getattr(getattr(dispatcher, "py_func", None), "__module__", "") or ""
            if not self.printed and module.split(".")[0] == "simthrow":
                self.printed = True
                print(message, file=stream or sys.stderr, flush=True)

        def on_end(self, ev):
            pass

    listener = Notice()
    event.register("numba:compile", listener)
    try:
        yield listener
    finally:
        event.unregister("numba:compile", listener)
