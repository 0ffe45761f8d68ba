"""``python -m knee_drake ...`` is the ``knee-drake`` command."""

import sys

from knee_drake.cli import main

sys.exit(main())
