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
import sys

BUNDLE = "xoscBundle"

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
try:
    import asam_qc
except ImportError as e:
    print(f"xosc_check.py: {e}: run with a python that has requirements-xosc.txt", file=sys.stderr)
    sys.exit(2)


def check(path, verbose):
    """Returns 0, 1 or 2 for one file, as the exit status."""
    path = os.path.abspath(path)
    if not os.path.isfile(path):
        print(f"{path}: no such file")
        return 2
    return asam_qc.run(path, BUNDLE, "qc_openscenario", verbose)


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
