"""``python -m trussmp``: the command line (Ctrl-C at any moment exits 130 with one line)."""

import sys

from .interrupt import install, interrupted

install()  # before the command line module's imports: a Ctrl-C always ends the command
try:
    from .cli import main
except BaseException as exc:
    if not interrupted(exc):  # an ImportError of a compiled module may be the KeyboardInterrupt it was in
        raise
    sys.stderr.write("trussmp: interrupted\n")
    sys.exit(130)

sys.exit(main())
