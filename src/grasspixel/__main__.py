"""``python -m grasspixel``: the same as the ``grasspixel`` command."""

import sys

from grasspixel.cli import main

sys.exit(main())
