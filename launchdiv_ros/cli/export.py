"""``launchdiv export BAG --format parquet|csv --out DIR [--json]``: a bag's response histories,
verdicts and sweeps as tidy tables (launchdiv_ros/bag/tables.py: columns and units).

Read through the trust rule (bag/history.py), like ``launchdiv analyze``; the bag is only read.
Parquet needs pyarrow, the ``export`` extra: without it the command says what to install, in
one line, and exits 2 before reading anything. CSV needs nothing more.
"""

from __future__ import annotations

import argparse

from launchdiv_ros.cli.common import add_json_flag, output_dir, print_json


def register(subparsers: argparse._SubParsersAction) -> None:
    from launchdiv_ros.bag.export import FORMATS

    p = subparsers.add_parser(
        "export", help="write a bag's response histories, verdicts and sweeps as tables",
        description="Read a recorded bag (through the trust rule, as analyze does) and write "
                    "DIR/samples (one row per run, time and station), DIR/verdicts (one row "
                    "per run), DIR/sweeps (one row per sweep) as Parquet or CSV, and "
                    "DIR/export.json (columns, units, notes). pandas reads each in one line: "
                    "pandas.read_parquet(DIR/'samples.parquet').")
    p.add_argument("bag", metavar="BAG", help="bag directory (metadata.yaml + .mcap) or .mcap")
    p.add_argument("--format", choices=FORMATS, default="parquet",
                   help="parquet (needs the export extra) or csv (default parquet)")
    p.add_argument("--out", metavar="DIR", type=output_dir, required=True,
                   help="the folder to write (created if missing)")
    add_json_flag(p)
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from launchdiv_ros.bag.export import require_pyarrow, write_tables
    from launchdiv_ros.bag.tables import bag_tables

    if args.format == "parquet":
        require_pyarrow()  # before the bag is read: one line and exit 2 when it is missing
    tables = bag_tables(args.bag)
    written = write_tables(tables, args.out, args.format)
    if args.json:
        print_json({"bag": tables.bag, "format": args.format,
                    "files": [str(p) for p in written],
                    "rows": {t.name: t.rows for t in tables.tables()},
                    "notes": list(tables.notes)})
        return 0
    for table in tables.tables():
        print(f"{args.out / f'{table.name}.{args.format}'}: {table.rows} rows "
              f"({', '.join(table.columns)})")
    for note in tables.notes:
        print(f"  note: {note}")
    return 0
