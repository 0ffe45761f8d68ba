"""``python -m knee_drake ...`` is the ``knee-drake`` command."""

import sys

from knee_drake.app.cli import main

sys.exit(main())
