"""What the benchmarks read about their own process."""

from __future__ import annotations


def rss_mb() -> float:
    """Resident memory of this process in MB (VmRSS of /proc/self/status); NaN where there is none."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    return float("nan")
