"""``python -m pile_drake.cli`` is ``pile-drake``."""

import sys

from . import main

sys.exit(main())
