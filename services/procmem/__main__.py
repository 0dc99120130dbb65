"""``python -m procmem`` is the ``procmem`` command."""

import sys

from procmem.cli import main

sys.exit(main())
