"""The landing report of recorded runs: figures like the paper's Figs. 5-9, MPC diagnostics, Table 2.

    python -m acls_report RUN.mcap [RUN2.mcap ...] [--out DIR]

Writes a self-contained folder (default: `report/` beside the first run's file): PNG figures
and an `index.html` that references them by relative path (no scripts, no external
resources: it reads offline), plus `touchdown.json` with the table's numbers (null where a
run has no value). The touchdown table is printed to stdout as well. Several runs are
overlaid in the figures and side by side in the table (e.g. LQTI only next to LQTI+MPC).

Every number shown is read from the MCAP file; nothing is recomputed from a model. A
truncated file (recorder killed: no footer) is reported as far as it is readable, with an
"INCOMPLETE RUN" note; a file that is not one of our runs is an error (RunFileError; exit
code 2 from the command line).

Modules, one job each: `load` (RunData from a recording), `table` (the touchdown table, text
and JSON), `figures` (the PNGs), `page` (index.html), `build` (the folder), `cli` (the command).
"""
from .build import Report, build_report, write_report
from .cli import main
from .load import RunData, load_run

__all__ = ["Report", "RunData", "build_report", "load_run", "main", "write_report"]
