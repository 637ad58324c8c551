"""python -m acls_graph.recover RUN [-o FIXED.mcap]

Rewrite what is readable of a run recording (typically one whose recorder was killed before it
finished the file: no summary, no footer, refused by indexed readers) as a valid, finished
MCAP file with rosbag2's metadata.yaml beside it: `acls_graph.recording.recover`. RUN is the
run's directory or its .mcap file; the default output is <file>.recovered.mcap beside the
input's file, so that the run directory becomes a bag of the recovered file. Prints what was
recovered per topic; exit code 0, or 2 (one line on stderr) for what is not one of our runs or an
output that exists already (never replaced without --force: it may be the good recording).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from acls_graph.recording import RunFileError, read_run, recover, resolve_run


def default_output(path: Path) -> Path:
    return path.with_name(f"{path.stem}.recovered{path.suffix or '.mcap'}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m acls_graph.recover",
                                     description="Rewrite the readable part of a run recording as a finished bag.")
    parser.add_argument("input", type=Path, help="the (truncated) run: its directory or .mcap file")
    parser.add_argument("-o", "--output", type=Path,
                        help="recovered .mcap file, metadata.yaml written beside it (default: INPUT.recovered.mcap)")
    parser.add_argument("--force", action="store_true", help="replace an OUTPUT (and its metadata.yaml) that exists")
    args = parser.parse_args(argv)
    try:
        source = resolve_run(args.input)
        output = args.output or default_output(source)
        if output.is_dir():
            raise RunFileError(f"{output}: -o is a directory; give the recovered .mcap file's path")
        if output.exists() and not args.force:
            raise RunFileError(f"{output}: exists; give --force to replace it, or another -o")
        written = recover(source, output)
        run = read_run(output)
    except RunFileError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except OSError as error:
        print(f"error: {error.filename or args.input}: {error.strerror}", file=sys.stderr)
        return 2
    info = run.metadata.get("recovered", {})
    state = "complete" if info.get("source_complete") == "true" else f"INCOMPLETE ({info.get('problem', '')})"
    print(f"source: {source}: {state}")
    print(f"recovered {written} messages to {output} (bag: {output.parent})")
    for topic in sorted(run.messages):
        msgs = run.messages[topic]
        span = f"{msgs[0][0] / 1e9:.3f} .. {msgs[-1][0] / 1e9:.3f} s" if msgs else "-"
        print(f"  {topic:28s} {len(msgs):6d}  {span}")
    records = sorted(name for name in run.metadata if name != "recovered")
    print(f"metadata records: {', '.join(records) if records else 'none (written at finish: lost)'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
