"""Test helpers: run a command, or a block of code, under a memory limit, so that a blow-up fails
the test (MemoryError, or a killed child) instead of taking the machine down.

``run_limited`` starts the command in a child with RLIMIT_AS set (``resource.setrlimit`` in
``preexec_fn``) and reports its exit code, stderr, wall time and peak resident memory
(``resource.getrusage(RUSAGE_CHILDREN)`` measured in a wrapper process, so only this child
counts). ``memory_limit`` lowers this process's own soft limit to its current size plus a
margin for the block, then puts it back.
"""

from __future__ import annotations

import json
import os
import re
import resource
import subprocess
import sys
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Iterator, Sequence

_WRAPPER = r"""
import json, resource, subprocess, sys, time
limit, argv = int(sys.argv[1]), sys.argv[2:]
def cap():
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
t0 = time.monotonic()
try:
    p = subprocess.run(argv, preexec_fn=cap, capture_output=True, text=True, timeout=float(__import__('os').environ.get('LIMIT_TIMEOUT_S', '60')))
    code, err = p.returncode, p.stderr
except subprocess.TimeoutExpired as exc:
    code, err = 'timeout', (exc.stderr or b'').decode() if isinstance(exc.stderr, bytes) else (exc.stderr or '')
seconds = time.monotonic() - t0
peak_kb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
print(json.dumps({'code': code, 'stderr': err, 'seconds': seconds, 'peak_mb': peak_kb / 1024}))
"""


@dataclass
class Limited:
    code: int | str  # exit code, negative for a signal, or "timeout"
    stderr: str
    seconds: float
    peak_mb: float  # peak resident memory of the command


def run_limited(argv: Sequence[str], *, memory_mb: int = 1024, timeout_s: float = 60.0,
                cwd: str | os.PathLike[str] | None = None) -> Limited:
    """Run ``argv`` with at most ``memory_mb`` of address space and ``timeout_s`` of wall time."""
    env = {**os.environ, "LIMIT_TIMEOUT_S": str(timeout_s)}
    out = subprocess.run([sys.executable, "-c", _WRAPPER, str(memory_mb * 1024 * 1024), *argv],
                         capture_output=True, text=True, cwd=cwd, env=env, timeout=timeout_s + 30)
    result = json.loads(out.stdout.strip().splitlines()[-1])
    return Limited(result["code"], result["stderr"], result["seconds"], result["peak_mb"])


def _vm_bytes() -> int:
    with open("/proc/self/status") as f:
        match = re.search(r"VmSize:\s+(\d+) kB", f.read())
    return int(match.group(1)) * 1024 if match else 0


@contextmanager
def memory_limit(extra_mb: int = 512) -> Iterator[None]:
    """Allow this process at most ``extra_mb`` more address space than it has now, for the block."""
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    cap = _vm_bytes() + extra_mb * 1024 * 1024
    if hard != resource.RLIM_INFINITY:
        cap = min(cap, hard)
    resource.setrlimit(resource.RLIMIT_AS, (cap, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))
