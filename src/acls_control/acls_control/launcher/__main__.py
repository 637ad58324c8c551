"""python -m acls_control.launcher: see acls_control.launcher.cli."""
import sys

from .cli import main

sys.exit(main())
