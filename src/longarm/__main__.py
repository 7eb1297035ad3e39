"""``python -m longarm``: the same as the ``longarm`` console script."""

import sys

from longarm.cli.main import main

sys.exit(main())
