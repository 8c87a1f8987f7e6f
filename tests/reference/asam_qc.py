"""Runs one of ASAM's qc-framework checker bundles on a file and prints what it found: the
part tests/reference/xosc_check.py (OpenSCENARIO XML) and xodr_check.py (OpenDRIVE) share.

For the file, in a fresh temporary directory (nothing is written next to the input), it
writes a qc-framework configuration

    <Config>
      <Param name="InputFile" value="/abs/FILE"/>
      <CheckerBundle application="BUNDLE">
        <Param name="resultFile" value="/tmp/.../result.xqar"/>
      </CheckerBundle>
    </Config>

runs the bundle's command line on it (`python -m MODULE.main -c config.xml`), then reads the
result (.xqar) with qc_baselib's Result. Prints one line: checkers completed / skipped /
failed to run, issues by level (ERROR, WARNING, INFORMATION); then the skipped checkers and
one indented line per ERROR and WARNING issue with its checker id, description and
locations. `verbose` also lists every checker's status and summary.
"""

import os
import subprocess
import sys
import tempfile
from xml.sax.saxutils import quoteattr

from qc_baselib import IssueSeverity, Result, StatusType

MAX_LISTED = 40  # issues printed per file and level; the rest are counted


def location_text(loc):
    where = []
    for f in loc.file_location:
        where.append(f"line {f.row} col {f.column}" if f.row is not None else f"offset {f.offset}")
    where += [x.xpath for x in loc.xml_location]
    where += [f"x={i.x:.2f} y={i.y:.2f} z={i.z:.2f}" for i in loc.inertial_location]
    where += [f"t={t.time}" for t in getattr(loc, "time_location", [])]
    return (", ".join(where) + ": " if where else "") + loc.description


def run(path, bundle, module, verbose, report=None):
    """Checks `path` (absolute) with `bundle` (the python package `module`): 0 (no ERROR
    issue), 1 (some) or 2 (the checker did not run, or a checker failed to run). `report`,
    a dict, receives the checker counts, the skipped checkers and the issue counts."""
    with tempfile.TemporaryDirectory(prefix="asam-qc-") as tmp:
        config = os.path.join(tmp, "config.xml")
        xqar = os.path.join(tmp, "result.xqar")
        with open(config, "w", encoding="utf-8") as f:
            f.write(
                '<?xml version="1.0" encoding="UTF-8"?>\n<Config>\n'
                f'  <Param name="InputFile" value={quoteattr(path)}/>\n'
                f'  <CheckerBundle application="{bundle}">\n'
                f'    <Param name="resultFile" value={quoteattr(xqar)}/>\n'
                "  </CheckerBundle>\n</Config>\n"
            )
        run = subprocess.run(
            [sys.executable, "-m", f"{module}.main", "-c", config],
            cwd=tmp, capture_output=True, text=True,
        )
        if run.returncode != 0 or not os.path.isfile(xqar):
            print(f"{path}: the checker did not run (exit {run.returncode})")
            print(run.stdout[-3000:] + run.stderr[-3000:], end="")
            return 2
        result = Result()
        result.load_from_file(xqar)
    if verbose:
        print(run.stderr, end="")
    status = {StatusType.COMPLETED: 0, StatusType.SKIPPED: 0, StatusType.ERROR: 0}
    issues = {level: [] for level in IssueSeverity}
    details, skipped = [], []
    for b in result.get_checker_bundle_results():
        for checker in b.checkers:
            status[checker.status] = status.get(checker.status, 0) + 1
            if checker.status == StatusType.SKIPPED:
                skipped.append(checker.checker_id)
            if checker.status == StatusType.ERROR or verbose:
                details.append(f"  {checker.status.value.upper()} {checker.checker_id}: "
                               f"{checker.summary.strip()}")
            for issue in checker.issues:
                issues[issue.level].append((checker.checker_id, issue))
    crashed = status[StatusType.ERROR]
    errors = len(issues[IssueSeverity.ERROR])
    verdict = "CANNOT CHECK" if crashed else "FAIL" if errors else "OK"
    print(f"{path}: {sum(status.values())} checkers ({status[StatusType.COMPLETED]} completed, "
          f"{status[StatusType.SKIPPED]} skipped, {crashed} failed to run); issues: "
          + ", ".join(f"{len(issues[lv])} {lv.name}" for lv in IssueSeverity)
          + f" -> {verdict}")
    if skipped:
        print("  skipped: " + ", ".join(skipped))
    for line in details:
        print(line)
    for level in (IssueSeverity.ERROR, IssueSeverity.WARNING):
        for checker_id, issue in issues[level][:MAX_LISTED]:
            locs = "; ".join(location_text(loc) for loc in issue.locations[:3])
            print(f"  {level.name} {checker_id}: {issue.description}" + (f" [{locs}]" if locs else ""))
        if len(issues[level]) > MAX_LISTED:
            print(f"  ... and {len(issues[level]) - MAX_LISTED} more {level.name} issues")
    if report is not None:
        report["checkers"] = {s.name.lower(): n for s, n in status.items()}
        report["skipped"] = skipped
        report["issues"] = {lv.name: len(issues[lv]) for lv in IssueSeverity}
    return 2 if crashed else 1 if errors else 0
