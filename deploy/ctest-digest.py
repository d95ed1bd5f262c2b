#!/usr/bin/env python3
"""What each failed test said, printed last so that a log's tail shows it.

CTest's --output-on-failure prints a failed test's output where it finished, which in
a long parallel run is far above the end of the log; CI keeps only the tail. This
reads the build folder's Testing/Temporary/LastTestsFailed.log and LastTest.log and
prints, for every failed test, the lines of its output that say what failed (gtest's
"Failure" and "[  FAILED  ]", the shell tests' "FAILED:", sanitizer reports,
"error") with the output's last lines, each test's excerpt bounded.

    python3 deploy/ctest-digest.py BUILD_DIR [--max-lines N]
"""
import argparse
import os
import re
import sys

# A line that says what failed; gtest's "Failure" is followed by the expectation.
MARKERS = re.compile(r"Failure$|\[  FAILED  \] [^0-9]|FAILED: |FAIL |ERROR: |error: |runtime error|Sanitizer|"
                     r"timed out|\*\*\*Timeout")
AFTER_FAILURE = 3  # lines kept after a gtest "Failure" line


def outputs(last_test_log):
    """{test name: output lines} from CTest's LastTest.log."""
    tests, name, lines, inside = {}, None, [], False
    with open(last_test_log, errors="replace") as f:
        for line in f:
            line = line.rstrip("\n")
            m = re.match(r"^\d+/\d+ Test: (.+)$", line)
            if m:
                name, lines, inside = m.group(1), [], False
            elif line.startswith("Output:") and name is not None:
                inside = True
            elif line == "<end of output>" and name is not None:
                tests[name] = lines[1:] if lines and set(lines[0]) == {"-"} else lines
                name, inside = None, False
            elif inside:
                lines.append(line)
    return tests


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("build")
    ap.add_argument("--max-lines", type=int, default=30)
    a = ap.parse_args()
    tmp = os.path.join(a.build, "Testing", "Temporary")
    failed_log = os.path.join(tmp, "LastTestsFailed.log")
    if not os.path.exists(failed_log):
        return 0
    failed = [l.strip().split(":", 1)[1] for l in open(failed_log) if ":" in l]
    if not failed:
        return 0
    texts = outputs(os.path.join(tmp, "LastTest.log")) if os.path.exists(os.path.join(tmp, "LastTest.log")) else {}
    print("\n==== what the %d failed test%s said (%s) ====" % (len(failed), "" if len(failed) == 1 else "s", a.build))
    for name in failed:
        lines = texts.get(name)
        print("---- %s" % name)
        if lines is None:
            print("  (no output recorded in LastTest.log)")
            continue
        marked, seen, keep = [], set(), 0
        for l in lines:
            if MARKERS.search(l):
                keep = AFTER_FAILURE if l.endswith("Failure") else 0
                if l not in seen:
                    seen.add(l)
                    marked.append(l)
            elif keep > 0:
                keep -= 1
                marked.append(l)
        tail = lines[-8:]
        shown = marked[: a.max_lines - len(tail)] + ["  ..."] + tail if marked else tail
        for l in shown:
            print("  " + l[:400])
    print("==== failed: %s" % ", ".join(failed))
    return 0


if __name__ == "__main__":
    sys.exit(main())
