"""``python -m physdyn`` runs the command line."""

import sys

from physdyn.cli import main

sys.exit(main())
