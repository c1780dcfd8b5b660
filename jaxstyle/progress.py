"""The one progress bar of the project: a tqdm bar when stderr is a terminal (and asked for), else nothing.

Training shows it over the steps, evaluation over each evaluator's training steps and the replications. Logs and
files never depend on it: the callers log their own progress lines.
"""

from __future__ import annotations

import sys


class Progress:
    """`update` and `close` do nothing when no bar is shown, so callers need no checks of their own."""

    def __init__(self, total: int, enabled: bool = True, initial: int = 0, desc: str | None = None,
                 unit: str = "step"):
        self.bar = None
        if enabled and sys.stderr.isatty():
            from tqdm import tqdm
            self.bar = tqdm(total=total, initial=initial, desc=desc, unit=unit, dynamic_ncols=True)

    @property
    def shown(self) -> bool:
        return self.bar is not None

    def update(self, steps: int = 1, postfix: str = "") -> None:
        if self.bar is not None:
            self.bar.update(steps)
            if postfix:
                self.bar.set_postfix_str(postfix, refresh=False)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
