"""``python -m at_suite`` runs the ``at-suite`` command line."""

import sys

from at_suite.cli import main

if __name__ == "__main__":
    sys.exit(main())
