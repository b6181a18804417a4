"""``python -m sampler``: see :mod:`sampler.cli`."""

import sys

from .cli import main

sys.exit(main())
