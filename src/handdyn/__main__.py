"""``python -m handdyn`` is the ``handdyn`` command."""

import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
