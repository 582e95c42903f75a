"""``python -m blocks``: the same as the ``blocks`` command."""

import sys

from blocks.cli.main import main

sys.exit(main())
