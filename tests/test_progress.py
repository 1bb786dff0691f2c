"""TerminalProgress: a bar on a terminal, nothing in scripts."""

from __future__ import annotations

import io

from loiterpath.progress import TerminalProgress


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_silent_when_not_a_tty_or_quiet():
    for stream, quiet in ((io.StringIO(), False), (_Tty(), True)):
        bar = TerminalProgress(quiet=quiet, stream=stream)
        for i in range(4):
            bar(i, 3, "upload")
        bar.close()
        assert stream.getvalue() == ""


def test_bar_on_a_tty_ends_each_stage_once():
    out = _Tty()
    bar = TerminalProgress(stream=out)
    bar(0, 5, "uploading")
    bar(5, 5, "uploading")
    bar(5, 5, "uploading")          # repeated completion: not drawn again
    bar(2, 2, "verifying")
    text = out.getvalue()
    assert text.count("\n") == 2 and "uploading" in text and "verifying" in text
    assert "[##############################] 5/5" in text
