"""The ``prehension`` console script.

Importing the command line takes a few tenths of a second (click, numpy); a
Ctrl-C pressed then would end the program in a Python traceback before the
command's own handler (:func:`prehension._cli_common.handle_errors`) is in
place. The script therefore imports it here, where a Ctrl-C ends with the
command line's one line and exit code.
"""

from __future__ import annotations

import sys

from prehension.exit_codes import INTERRUPTED_EXIT


def main() -> None:
    """Run ``prehension``; a Ctrl-C while it is still starting ends it quietly."""
    try:
        from prehension.cli import main as cli
    except KeyboardInterrupt:
        sys.stderr.write("prehension: interrupted\n")
        raise SystemExit(INTERRUPTED_EXIT) from None
    cli()
