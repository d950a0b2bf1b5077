"""``python -m hsehv_sim``."""

import sys

from .cli import main

sys.exit(main())
