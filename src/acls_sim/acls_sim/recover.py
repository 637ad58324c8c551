"""python -m acls_sim.recover BROKEN.mcap [-o FIXED.mcap]

Rewrite what is readable of a run recording (typically one whose recorder was killed before it
finished the file: no summary, no footer, refused by indexed readers) as a valid, finished
MCAP file: `acls_graph.recording.recover`. The default output is BROKEN.recovered.mcap beside
the input. Prints what was recovered per topic; exit code 0, or 2 (one line on stderr) for a
file that is not one of our runs.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from acls_graph.recording import RunFileError, read_run, recover


def default_output(path: Path) -> Path:
    return path.with_name(f"{path.stem}.recovered{path.suffix or '.mcap'}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m acls_sim.recover",
                                     description="Rewrite the readable part of a run recording as a finished MCAP.")
    parser.add_argument("input", type=Path, help="the (truncated) run .mcap file")
    parser.add_argument("-o", "--output", type=Path, help="recovered file (default: INPUT.recovered.mcap)")
    args = parser.parse_args(argv)
    output = args.output or default_output(args.input)
    try:
        written = recover(args.input, output)
        run = read_run(output)
    except RunFileError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except OSError as error:
        print(f"error: {output}: {error.strerror}", file=sys.stderr)
        return 2
    info = run.metadata.get("recovered", {})
    state = "complete" if info.get("source_complete") == "true" else f"INCOMPLETE ({info.get('problem', '')})"
    print(f"source: {args.input}: {state}")
    print(f"recovered {written} messages to {output}")
    for topic in sorted(run.messages):
        msgs = run.messages[topic]
        if msgs:
            span = f"{msgs[0][0] / 1e9:.3f} .. {msgs[-1][0] / 1e9:.3f} s"
        else:
            span = "-"
        print(f"  {topic:28s} {len(msgs):6d}  {span}")
    records = sorted(name for name in run.metadata if name != "recovered")
    print(f"metadata records: {', '.join(records) if records else 'none (written at finish: lost)'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
