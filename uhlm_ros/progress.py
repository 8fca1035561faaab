"""One progress bar for every long job (the graph's episodes, sweep cells, tuning candidates).

A thin layer over ``tqdm``: the same look, ETA and non-TTY behaviour everywhere. On a terminal
the bar redraws in place; when the stream is not a TTY (CI logs, files) it prints at most one
line per ``mininterval`` seconds instead of carriage-return noise, and ``disable=True`` prints
nothing. Pure Python, no rclpy.
"""
import sys

from tqdm import tqdm


def progress(total, desc='', unit='it', stream=None, disable=False, mininterval=None):
    """A progress bar over ``total`` units, written to ``stream`` (default: stderr).

    Use it as a context manager and call ``bar.update(n)``; ``bar.set_postfix_str(s)`` shows
    the last result next to the bar, ``bar.write(s)`` prints a line above it.
    """
    stream = sys.stderr if stream is None else stream
    tty = bool(getattr(stream, 'isatty', lambda: False)())
    if mininterval is None:
        mininterval = 0.1 if tty else 5.0
    return tqdm(total=total, desc=desc, unit=unit, file=stream, disable=disable,
                mininterval=mininterval, dynamic_ncols=tty, ncols=None if tty else 100,
                leave=True, ascii=not tty)
