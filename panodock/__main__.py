import sys

from panodock.cli import main

sys.exit(main())
