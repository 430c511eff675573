"""The progress display of ``ftw.evaluate(..., progress=True)`` and
``ftw.design(..., progress=True)``.

A ``tqdm`` bar when tqdm is installed (``tqdm.auto``: a widget in a Jupyter
notebook, text in a terminal), else one line on stderr rewritten in place.
Either shows the elapsed time each event carries.
"""

import sys


class Display:
    """A callable for the ``progress`` argument: called with each event dict,
    ``close()`` at the end (the package calls it)."""

    def __init__(self, what):
        self.what = what
        self.bar = None
        self.line = ""
        try:
            from tqdm.auto import tqdm
        except ImportError:
            tqdm = None
        self.tqdm = tqdm

    def _counts(self, event):
        if "total" in event:
            return event["done"], event["total"], "task points"
        if "generation" in event:
            # Generations count from 1: generation g done is g of them.
            return event["generation"], event["max_generations"], "generations"
        return None, None, event.get("phase", "")

    def __call__(self, event):
        n, total, unit = self._counts(event)
        phase = event.get("phase", "")
        note = ""
        if "run_best" in event:
            note = f"best {100.0 * event['run_best']:.4f}%"
        if self.tqdm is not None:
            if self.bar is None and total is not None:
                self.bar = self.tqdm(total=total, desc=f"{self.what} ({unit})", unit="")
            if self.bar is not None:
                if n is not None:
                    self.bar.n = n
                self.bar.set_postfix_str(f"{phase} {note}".strip(), refresh=False)
                self.bar.refresh()
            return
        count = f"{n}/{total} {unit}" if total is not None else phase
        self.line = f"{self.what}: {count}, {event['elapsed']:.1f} s {note}".rstrip()
        sys.stderr.write("\r" + self.line)
        sys.stderr.flush()

    def close(self):
        if self.bar is not None:
            self.bar.close()
            self.bar = None
        elif self.line:
            sys.stderr.write("\n")
            sys.stderr.flush()
            self.line = ""
