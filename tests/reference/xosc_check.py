#!/usr/bin/env python3
"""Checks OpenSCENARIO XML files with ASAM's OpenSCENARIO XML checker bundle.

    xosc_check.py [-v] FILE.xosc [FILE2.xosc ...]

Run it with the python of a virtual environment holding tests/reference/requirements-xosc.txt
(asam-qc-openscenarioxml 1.0.0, bundle "xoscBundle" v1.0.0-rc.1, on asam-qc-baselib 1.1.0).

For each file, in a fresh temporary directory (nothing is written next to the input), it
writes a qc-framework configuration

    <Config>
      <Param name="InputFile" value="/abs/FILE.xosc"/>
      <CheckerBundle application="xoscBundle">
        <Param name="resultFile" value="/tmp/.../result.xqar"/>
      </CheckerBundle>
    </Config>

runs the bundle's command line on it (`qc_openscenario -c config.xml`, here as
`python -m qc_openscenario.main -c config.xml`; 1.0.0 has no option taking the .xosc itself,
and always runs all 17 checkers, the config's <Checker> entries and levels are not read),
then reads the result (.xqar) with qc_baselib's Result. The bundle checks XML
well-formedness, the root tag, the FileHeader and its version, the XSD of that version
(1.0 to 1.3 shipped inside the package; issues from the schema name the XSD message and
line in their location), entity, variable, storyboard, signal and controller references,
unique names on a level, catalog parameters and a few data-type rules. A checker whose
preconditions fail (e.g. the reference checks after an invalid schema) or whose rule is newer
than the file's version is SKIPPED; a RoadNetwork/LogicFile is resolved next to the input.

Prints one line per file: checkers completed / skipped / failed to run, issues by level
(ERROR, WARNING, INFORMATION), then one indented line per ERROR and WARNING issue with its
checker id, description and locations. -v also lists every checker's status and summary.

Exit status: 0 when no file has an ERROR-level issue (warnings do not fail), 1 when one has,
2 when the checker cannot run (package missing, no result written, a checker raised, a file
missing); 2 wins over 1.
"""

import os
import subprocess
import sys
import tempfile
from xml.sax.saxutils import quoteattr

BUNDLE = "xoscBundle"
MAX_LISTED = 40  # issues printed per file and level; the rest are counted

try:
    from qc_baselib import IssueSeverity, Result, StatusType
except ImportError as e:
    print(f"xosc_check.py: {e}: run with a python that has requirements-xosc.txt", file=sys.stderr)
    sys.exit(2)


def location_text(loc):
    where = []
    for f in loc.file_location:
        where.append(f"line {f.row} col {f.column}" if f.row is not None else f"offset {f.offset}")
    where += [x.xpath for x in loc.xml_location]
    where += [f"x={i.x} y={i.y} z={i.z}" for i in loc.inertial_location]
    where += [f"t={t.time}" for t in loc.time_location]
    return (", ".join(where) + ": " if where else "") + loc.description


def check(path, verbose):
    """Returns 0, 1 or 2 for one file, as the exit status."""
    path = os.path.abspath(path)
    if not os.path.isfile(path):
        print(f"{path}: no such file")
        return 2
    with tempfile.TemporaryDirectory(prefix="xosc-check-") as tmp:
        config = os.path.join(tmp, "config.xml")
        xqar = os.path.join(tmp, "result.xqar")
        with open(config, "w", encoding="utf-8") as f:
            f.write(
                '<?xml version="1.0" encoding="UTF-8"?>\n<Config>\n'
                f'  <Param name="InputFile" value={quoteattr(path)}/>\n'
                f'  <CheckerBundle application="{BUNDLE}">\n'
                f'    <Param name="resultFile" value={quoteattr(xqar)}/>\n'
                "  </CheckerBundle>\n</Config>\n"
            )
        run = subprocess.run(
            [sys.executable, "-m", "qc_openscenario.main", "-c", config],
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
    details = []
    for bundle in result.get_checker_bundle_results():
        for checker in bundle.checkers:
            status[checker.status] = status.get(checker.status, 0) + 1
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
    for line in details:
        print(line)
    for level in (IssueSeverity.ERROR, IssueSeverity.WARNING):
        for checker_id, issue in issues[level][:MAX_LISTED]:
            locs = "; ".join(location_text(loc) for loc in issue.locations)
            print(f"  {level.name} {checker_id}: {issue.description}" + (f" [{locs}]" if locs else ""))
        if len(issues[level]) > MAX_LISTED:
            print(f"  ... and {len(issues[level]) - MAX_LISTED} more {level.name} issues")
    return 2 if crashed else 1 if errors else 0


def main(argv):
    verbose = "-v" in argv
    files = [a for a in argv if a != "-v"]
    if not files or any(a.startswith("-") for a in files):
        print(__doc__.split("\n\n")[1], file=sys.stderr)
        return 2
    codes = [check(f, verbose) for f in files]
    return 2 if 2 in codes else 1 if 1 in codes else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
