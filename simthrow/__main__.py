"""``python -m simthrow``: the same as the ``simthrow`` command."""

import sys

from simthrow.cli import main

sys.exit(main())
