"""python -m acls_bringup.launcher: see acls_bringup.launcher.cli."""
import sys

from .cli import main

sys.exit(main())
