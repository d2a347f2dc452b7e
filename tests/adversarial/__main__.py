"""``python -m tests.adversarial``: see :mod:`.run`."""

import sys

from .run import main

sys.exit(main())
