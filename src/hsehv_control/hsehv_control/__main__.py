"""``python -m hsehv_control evaluate|tune``."""

import sys

from .cli import main

sys.exit(main())
