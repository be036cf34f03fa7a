"""``python -m anticipation.cli``: the ``anticipation`` command."""

import sys

from anticipation.cli import main

sys.exit(main())
