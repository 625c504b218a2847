"""Progress while waiting for a batch or a tuning: tqdm when it is installed, else one text
line on stderr that rewrites itself."""

from __future__ import annotations

import sys
from typing import Optional


class Progress:
    def __init__(self, total: Optional[int], description: str, enabled: bool = True) -> None:
        self.total = total
        self.description = description
        self.enabled = enabled
        self._done = 0
        self._bar = None
        self._width = 0
        if not enabled:
            return
        try:
            from tqdm import tqdm  # type: ignore
            self._bar = tqdm(total=total, desc=description, unit="run", leave=True)
        except ImportError:
            self._bar = None

    def update(self, done: int, note: str = "") -> None:
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.update(max(0, done - self._done))
            if note:
                self._bar.set_postfix_str(note)
        else:
            total = "?" if self.total is None else str(self.total)
            line = f"{self.description}: {done}/{total} {note}".rstrip()
            sys.stderr.write("\r" + line.ljust(self._width))
            sys.stderr.flush()
            self._width = max(self._width, len(line))
        self._done = max(self._done, done)

    def close(self, note: str = "") -> None:
        if not self.enabled:
            return
        if self._bar is not None:
            if note:
                self._bar.set_postfix_str(note)
            self._bar.close()
        else:
            self.update(self._done, note)
            sys.stderr.write("\n")
            sys.stderr.flush()
