"""The command line's exit codes (docs/cli.md "Output and exit codes").

A module of their own, importing nothing of the project: the console script
(:mod:`prehension.console`) needs one before the command line is imported, and
the pool's workers (:mod:`prehension.parallel`) one without importing it.
"""

from __future__ import annotations

import signal

#: Bad input: one line on stderr naming the file; click's usage errors exit with 2.
INPUT_ERROR_EXIT = 1
#: Ended by Ctrl-C (128 + SIGINT, as shells report it).
INTERRUPTED_EXIT = 128 + signal.SIGINT
#: Ended by SIGTERM (128 + SIGTERM).
TERMINATED_EXIT = 128 + signal.SIGTERM
