"""``python -m lfgraph``: the same as the ``lfgraph`` command."""

import sys

from lfgraph.cli import main

sys.exit(main())
