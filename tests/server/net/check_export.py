#!/usr/bin/env python3
"""Reads an experiment's export zip with Python's own zipfile (a reader independent of the
server's writer) and prints a JSON summary for serve_data_test: the files in the zip, each CRC
checked (testzip) and every member's method (8 = deflated); each CSV's header and rows, read
with the csv module; and whether the data dictionary covers every column of every file, and no
column that is not there.

usage: check_export.py EXPORT.zip  (exit 0 with the summary on stdout; 1 when the zip is bad)
"""
import csv
import io
import json
import sys
import zipfile


def main(path):
    with zipfile.ZipFile(path) as z:
        bad = z.testzip()  # reads every member, checks its CRC-32
        if bad is not None:
            print(json.dumps({"error": "bad CRC in " + bad}))
            return 1
        out = {"files": [], "methods": {}, "tables": {}}
        for info in z.infolist():
            out["files"].append(info.filename)
            out["methods"][info.filename] = info.compress_type
            text = z.read(info).decode("utf-8")
            rows = list(csv.reader(io.StringIO(text, newline="")))
            out["tables"][info.filename] = {"header": rows[0] if rows else [], "rows": rows[1:]}
    described = {(r[0], r[1]) for r in out["tables"].get("data_dictionary.csv", {"rows": []})["rows"]}
    present = {(f, c) for f, t in out["tables"].items() for c in t["header"]}
    out["undescribed"] = sorted("%s:%s" % fc for fc in present - described)
    out["described_absent"] = sorted("%s:%s" % fc for fc in described - present)
    # every row as long as its header
    out["ragged"] = sorted(f for f, t in out["tables"].items() if any(len(r) != len(t["header"]) for r in t["rows"]))
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
