"""``python -m hsehv_opt``: see :mod:`hsehv_opt.cli`."""

import sys

from hsehv_opt.cli import main

sys.exit(main())
