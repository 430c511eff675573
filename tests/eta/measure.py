#!/usr/bin/env python3
"""The ETA of `ftw design` against the truth: runs each job, stamps every
progress line on stderr with the wall time it arrived, and at 10%, 25%,
50%, 75% and 90% of the run compares the last time left shown (the whole
job's, `ETA A to B (whole job)`) with the time the run really had left.

    tests/eta/measure.py target/release/ftw examples/jobs/e2e.toml ...

Prints a Markdown table (docs/designer.md, "Time left"): the job, its wall
time, and at each point the range shown, the time really left and whether
it fell inside the range (or by how much it missed).
"""
import re
import subprocess
import sys
import tempfile
import time

ETA = re.compile(r"\| ETA (.+?) \(whole job\)")
POINTS = (0.10, 0.25, 0.50, 0.75, 0.90)


def seconds(text):
    """`1 h 02 min`, `3 min 05 s` or `12 s` as seconds."""
    total = 0.0
    for value, unit in re.findall(r"(\d+) (h|min|s)\b", text):
        total += float(value) * {"h": 3600, "min": 60, "s": 1}[unit]
    return total


def time_left(line):
    """The (fewest, most) seconds a progress line shows, or None."""
    m = ETA.search(line)
    if not m:
        return None
    parts = m.group(1).split(" to ")
    lo = seconds(parts[0])
    hi = seconds(parts[-1])
    return lo, hi


def run(ftw, job):
    """[(seconds since start, (lo, hi))] for the lines with an ETA, and the
    run's wall time."""
    with tempfile.TemporaryDirectory() as out:
        start = time.monotonic()
        p = subprocess.Popen(
            [ftw, "design", job, "--out", out, "--force"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        seen = []
        for line in p.stderr:
            eta = time_left(line)
            if eta is not None:
                seen.append((time.monotonic() - start, eta))
        if p.wait() != 0:
            sys.exit(f"{job}: ftw design failed")
        return seen, time.monotonic() - start


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    ftw, jobs = sys.argv[1], sys.argv[2:]
    print("| job | wall | at | shown | really left | inside |")
    print("|---|---:|---:|---|---:|---|")
    for job in jobs:
        seen, total = run(ftw, job)
        name = job.rsplit("/", 1)[-1]
        for f in POINTS:
            before = [s for s in seen if s[0] <= f * total]
            if not before:
                print(f"| {name} | {total:.1f} s | {int(f * 100)}% | (no ETA yet) | {total * (1 - f):.1f} s | - |")
                continue
            t, (lo, hi) = before[-1]
            left = total - t
            # The range is shown rounded to whole seconds.
            if lo - 0.5 <= left <= hi + 0.5:
                verdict = "yes"
            elif left < lo:
                verdict = f"no: {lo - left:.1f} s sooner"
            else:
                verdict = f"no: {left - hi:.1f} s later"
            shown = f"{lo:.0f} s" if lo == hi else f"{lo:.0f} to {hi:.0f} s"
            print(f"| {name} | {total:.1f} s | {int(f * 100)}% ({t:.1f} s) | {shown} | {left:.1f} s | {verdict} |")


if __name__ == "__main__":
    main()
