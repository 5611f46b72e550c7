"""``python -m wave_control``."""

import sys

from wave_control.cli import main

sys.exit(main())
