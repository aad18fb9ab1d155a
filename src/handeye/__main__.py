"""``python -m handeye``: the command-line interface."""

import sys

from handeye.cli.main import main

sys.exit(main())
