"""``python -m pgpp_geo``: the ``pgpp`` command."""

import sys

from pgpp_geo.cli import main

if __name__ == "__main__":
    sys.exit(main())
