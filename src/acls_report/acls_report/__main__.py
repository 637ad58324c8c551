"""python -m acls_report: see acls_report.cli."""
import sys

from .cli import main

sys.exit(main())
