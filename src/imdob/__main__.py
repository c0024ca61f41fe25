"""``python -m imdob``: the same entry point as the ``imdob`` console script."""

import sys

from imdob.cli import main

sys.exit(main())
