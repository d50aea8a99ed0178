"""Shared command-line handling of the benchmark scripts (``--quick``, ``--repeat``)."""

import argparse
import sys


def parse(description: str):
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--quick", action="store_true", help="one repetition each: proves the script runs, measures nothing")
    p.add_argument("--repeat", type=int, default=31, help="samples per median (default 31)")
    args = p.parse_args()
    args.repeat = 1 if args.quick else args.repeat
    return args


def progress(label: str) -> None:
    print(f"  measuring {label} ...", file=sys.stderr, flush=True)
