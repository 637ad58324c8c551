"""python -m acls_control.report: see acls_control.report.cli."""
import sys

from .cli import main

sys.exit(main())
