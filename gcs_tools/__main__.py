"""``python -m gcs_tools``: the same as the ``sitl-gcs`` console script."""

import sys

from gcs_tools.cli import main

if __name__ == "__main__":
    sys.exit(main())
