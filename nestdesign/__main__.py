"""``python -m nestdesign ...``: the command-line interface, as the ``nestdesign`` script."""

import sys

from nestdesign.cli import main

sys.exit(main())
