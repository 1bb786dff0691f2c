"""Coverage-guided fuzzing with atheris (libFuzzer), bounded in time; skipped without atheris.

atheris is the optional extra ``fuzz`` (``pip install loiterpath[fuzz]``). The mission readers, the
track readers (.tlog, .csv) and the solver are fuzzed together in one child process for a few seconds
(``-max_total_time``, ``LOITERPATH_FUZZ_SECONDS``, default 3) with a per-input time-out of 3 s; see
``_atheris_targets.py``. A finding fails the test with libFuzzer's report (the input is left in the
test's temporary folder).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("atheris")

TARGETS = Path(__file__).with_name("_atheris_targets.py")
SECONDS = int(os.environ.get("LOITERPATH_FUZZ_SECONDS", "3"))


def test_atheris_all_targets(tmp_path):
    target = "all"
    work = tmp_path / "work"
    work.mkdir()
    cmd = [sys.executable, str(TARGETS), target, str(work), f"-max_total_time={SECONDS}", "-timeout=3",
           "-rss_limit_mb=1024", f"-artifact_prefix={tmp_path}/", "-seed=1", "-print_final_stats=1"]
    r = subprocess.run(cmd, capture_output=True, timeout=SECONDS + 60, env=dict(os.environ, MPLBACKEND="Agg"))
    log = r.stderr.decode(errors="replace")
    assert r.returncode == 0, f"atheris found a problem in {target}:\n{log[-4000:]}"
    assert "Done" in log or "stat::number_of_executed_units" in log, log[-2000:]
