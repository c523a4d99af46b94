"""``python -m paintnet`` runs the command line."""

import sys

from paintnet.cli import main

sys.exit(main())
