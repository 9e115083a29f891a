"""The ``scorbot`` console script: a Ctrl-C while the toolkit's modules are still importing (a few
hundred ms at start-up) ends with status 130 and one line, not a traceback; then
:func:`toolkit.cli.main` takes over (it handles Ctrl-C and SIGTERM itself)."""

from __future__ import annotations

import os
import signal
import sys


def main() -> int:
    def early(signum, frame):  # nothing is written yet: leave at once (an exception here would
        # surface inside the import machinery's own callbacks as "Exception ignored")
        os.write(2, b"scorbot: interrupted (Ctrl-C) while starting\n")
        os._exit(128 + signum)

    signal.signal(signal.SIGINT, early)
    from .cli import main as cli_main  # the imports a Ctrl-C could hit

    signal.signal(signal.SIGINT, signal.default_int_handler)  # from here: KeyboardInterrupt, as cli expects
    return cli_main()


if __name__ == "__main__":
    sys.exit(main())
