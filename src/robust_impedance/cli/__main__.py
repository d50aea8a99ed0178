"""``python -m robust_impedance.cli``: the command line."""

import sys

from robust_impedance.cli import main

sys.exit(main())
