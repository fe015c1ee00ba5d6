"""``python -m panodock``: the ``panodock`` command (the harness CLI); the one file the layer rule exempts."""

import sys

from panodock.harness.cli import main

sys.exit(main())
