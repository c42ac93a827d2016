"""``python -m formation_control``: the ``formation`` command."""

import sys

from formation_control.cli.main import main

sys.exit(main())
