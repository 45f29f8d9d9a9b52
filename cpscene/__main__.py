"""``python -m cpscene``: the same as the ``cpscene`` command."""

import sys

from cpscene.cli import main

sys.exit(main())
