"""``python -m lqpscen``: the same as the ``lqpscen`` command."""

import sys

from lqpscen.cli import main

sys.exit(main())
