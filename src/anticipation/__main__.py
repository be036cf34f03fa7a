"""``python -m anticipation``: the ``anticipation`` command (same as the console script)."""

import sys

from anticipation.cli import main

sys.exit(main())
