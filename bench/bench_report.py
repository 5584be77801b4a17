"""Report wall time from one recorded bag: serial (one process) against the figure pool.

Usage: ``python bench/bench_report.py [BAG] [--repeat N]``; BAG defaults to a fresh
``launchdiv run --no-report`` of the sample vehicle in a temporary directory. Each repeat writes
the report both ways, each in a fresh interpreter (alternating which goes first, so machine
load hits both alike); the script prints the best and median times and the ratio
parallel/serial from this same run, and checks both ways wrote the same set of files.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

_ONE_REPORT = """
import json, sys, time
start = time.perf_counter()
from launchdiv_ros.report import write_bag_report
files = write_bag_report(sys.argv[1], sys.argv[2], workers=int(sys.argv[3]))
print(json.dumps({"seconds": time.perf_counter() - start,
                  "files": sorted([*files.figures, files.markdown.name])}))
"""


def _time_report(bag: Path, out: Path, workers: int) -> tuple[float, set[str]]:
    """One report in a fresh interpreter, as ``launchdiv run`` pays it: the import of the report
    module, the bag read, matplotlib's start-up and every figure (interpreter start excluded)."""
    import json

    done = subprocess.run([sys.executable, "-c", _ONE_REPORT, str(bag), str(out), str(workers)],
                          check=True, capture_output=True, text=True)
    result = json.loads(done.stdout.strip().splitlines()[-1])
    return float(result["seconds"]), set(result["files"])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("bag", nargs="?", default=None)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    scratch = Path(tempfile.mkdtemp(prefix="bench_report_"))
    bag = Path(args.bag) if args.bag else scratch / "bag"
    if args.bag is None:
        launchdiv = Path(sys.executable).with_name("launchdiv")
        subprocess.run([str(launchdiv), "run", "--out", str(bag), "--no-report"], check=True,
                       stdout=subprocess.DEVNULL)
    times: dict[int, list[float]] = {1: [], 2: []}
    written: dict[int, set[str]] = {}
    for k in range(args.repeat):
        for workers in ((1, 2) if k % 2 == 0 else (2, 1)):
            elapsed, names = _time_report(bag, scratch / f"out{k}_w{workers}", workers)
            times[workers].append(elapsed)
            written[workers] = names
    for workers, label in ((1, "serial  "), (2, "parallel")):
        print(f"{label} ({workers} process{'es' if workers > 1 else ''}): best "
              f"{min(times[workers]):.2f} s, median {statistics.median(times[workers]):.2f} s "
              f"over {args.repeat}")
    print(f"ratio parallel/serial: best {min(times[2]) / min(times[1]):.2f}, median "
          f"{statistics.median(times[2]) / statistics.median(times[1]):.2f}")
    same = written[1] == written[2]
    print(f"same files both ways: {same} ({len(written[1])} files)")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
