"""Record every CLI command's ``--json`` output on the paper scenario, or compare with a record.

Timings (keys naming seconds, wall time or dates) and the paths of written files are dropped
(the temporary folder in a quoted command line reads ``{tmp}``),
and floats are compared to 1e-9 relative (a refactoring may reorder floating-point sums),
so what remains must be the same before and after a change that should not alter results::

    python analysis/compare_cli.py --record before.json     # on the old code
    python analysis/compare_cli.py --check before.json      # on the new code

Exit code 0 when every command matches, 1 otherwise (each difference is printed).
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

#: Each entry: the arguments after ``imdob`` (``--json`` is appended).
COMMANDS: tuple[tuple[str, ...], ...] = (
    ("poles",),
    ("poles", "--symbolic"),
    ("poles", "--frequencies", "0,1,4", "--sigma", "0.01"),
    ("loop",),
    ("loop", "--configuration", "0.3,1.1", "--m-bar", "0.8"),
    ("lmi",),
    ("lmi", "--set", "box"),
    ("lmi", "--set", "ratio"),
    ("simulate", "--controller", "nominal"),
    ("simulate", "--controller", "ct"),
    ("simulate", "--controller", "proposed", "--sigma", "0.01"),
    ("simulate", "--controller", "chen"),
    ("report", "--out", "{tmp}/report", "--quiet"),
)

#: Keys dropped before comparing: timings and where files were written.
_VOLATILE = {"files", "out", "out_dir", "path", "paths", "trajectory", "date", "created"}
_VOLATILE_SUFFIXES = ("seconds", "wall", "_time_s", "elapsed")
_RTOL = 1e-9


def _volatile(key: str) -> bool:
    key = key.lower()
    return key in _VOLATILE or key.endswith(_VOLATILE_SUFFIXES) or "wall" in key


def _strip(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _strip(v) for k, v in value.items() if not _volatile(k)}
    if isinstance(value, list):
        return [_strip(v) for v in value]
    return value


def run_all() -> dict[str, Any]:
    """Run every command with ``--json``; return ``{command line: stripped JSON}``."""
    results: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for command in COMMANDS:
            args = [a.format(tmp=tmp) for a in command]
            proc = subprocess.run(
                [sys.executable, "-m", "imdob", *args, "--json"],
                capture_output=True,
                text=True,
                check=False,
            )
            key = " ".join(command)
            # the temporary folder as written in the command lines the outputs quote
            stdout = proc.stdout.replace(tmp, "{tmp}")
            out = json.loads(stdout) if stdout.strip() else None
            results[key] = {"exit": proc.returncode, "json": _strip(out)}
            written = Path(tmp, "report", "results.json")
            if command[0] == "report" and written.exists():
                text = written.read_text().replace(tmp, "{tmp}")
                results[key]["results.json"] = _strip(json.loads(text))
            print(f"{key}: exit {proc.returncode}", file=sys.stderr)
    return results


def differences(old: Any, new: Any, where: str = "") -> list[str]:
    """Human-readable list of the places where ``new`` differs from ``old``."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = [f"{where}/{k}: only before" for k in old.keys() - new.keys()]
        out += [f"{where}/{k}: only after" for k in new.keys() - old.keys()]
        for k in old.keys() & new.keys():
            out += differences(old[k], new[k], f"{where}/{k}")
        return out
    if isinstance(old, list) and isinstance(new, list):
        if len(old) != len(new):
            return [f"{where}: length {len(old)} -> {len(new)}"]
        return [
            d
            for i, (a, b) in enumerate(zip(old, new, strict=True))
            for d in differences(a, b, f"{where}[{i}]")
        ]
    both_numbers = all(isinstance(v, int | float) and not isinstance(v, bool) for v in (old, new))
    if both_numbers:
        if math.isclose(old, new, rel_tol=_RTOL, abs_tol=1e-300):
            return []
        return [f"{where}: {old!r} -> {new!r}"]
    return [] if old == new else [f"{where}: {old!r} -> {new!r}"]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--record", metavar="FILE", help="write the outputs to FILE")
    group.add_argument("--check", metavar="FILE", help="compare the outputs with FILE")
    args = parser.parse_args()
    results = run_all()
    if args.record:
        Path(args.record).write_text(json.dumps(results, indent=1, sort_keys=True) + "\n")
        return 0
    found = differences(json.loads(Path(args.check).read_text()), results)
    for line in found:
        print(line)
    print(f"{len(COMMANDS)} commands, {len(found)} differences")
    return 1 if found else 0


if __name__ == "__main__":
    raise SystemExit(main())
