"""``python -m footfall``: the same command as the ``footfall`` console script."""

import sys

from footfall.cli import main

sys.exit(main())
