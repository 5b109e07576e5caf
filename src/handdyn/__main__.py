"""``python -m handdyn`` is the ``handdyn`` command."""

import sys

from .cli import main

sys.exit(main())
