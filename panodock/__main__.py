import sys

from panodock.harness.cli import main

sys.exit(main())
