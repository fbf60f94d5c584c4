#!/usr/bin/env python3
"""Packs a folder of CSV files into one fuzz input of sections "--- NAME\\n<lines>" (the form the
CSV-set fuzz targets split again, fuzz/fuzz_input.hpp), each file cut to its first N lines.

    pack_csv_set.py FOLDER OUTPUT [--lines N]
"""
import argparse
import pathlib

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("folder", type=pathlib.Path)
parser.add_argument("output", type=pathlib.Path)
parser.add_argument("--lines", type=int, default=40, help="lines kept of each file (default 40)")
args = parser.parse_args()

parts = []
for f in sorted(args.folder.iterdir()):
    if f.is_file() and f.suffix in (".csv", ".txt"):
        with f.open() as text:
            head = [line for _, line in zip(range(args.lines), text)]
        parts.append(f"--- {f.name}\n" + "".join(head))
args.output.parent.mkdir(parents=True, exist_ok=True)
args.output.write_text("".join(parts))
