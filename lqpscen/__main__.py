"""``python -m lqpscen``: the same as the ``lqpscen`` command."""

import sys

from lqpscen.cli import entry

sys.exit(entry())
