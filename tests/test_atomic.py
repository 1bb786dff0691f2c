"""loiterpath.atomic: whole-or-nothing writes on each of its three routes (anonymous file linked,
anonymous file copied when linking is refused, named temporary file without O_TMPFILE)."""

from __future__ import annotations

import os
from unittest import mock

import pytest

import loiterpath.atomic as atomic
from loiterpath.errors import InputError

ROUTES = {
    "o_tmpfile": {"_mode_for": atomic._mode_for},  # (patch.multiple needs one name: unchanged)
    "copy": {"_link_anonymous": mock.Mock(side_effect=OSError(18, "Invalid cross-device link"))},
    "named": {"_anonymous_file": mock.Mock(return_value=None)},
}


@pytest.mark.parametrize("route", list(ROUTES))
def test_write_replace_mode_and_no_debris(tmp_path, route):
    target = tmp_path / "f.txt"
    with mock.patch.multiple(atomic, **ROUTES[route]):
        atomic.write_text_atomic(target, "one")
        os.chmod(target, 0o640)
        atomic.write_text_atomic(target, "two")
    assert target.read_text() == "two"
    assert target.stat().st_mode & 0o777 == 0o640          # an overwritten file keeps its mode
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.txt"]


@pytest.mark.parametrize("route", list(ROUTES))
def test_abort_and_exception_leave_the_old_file(tmp_path, route):
    target = tmp_path / "f.txt"
    target.write_text("old")
    with mock.patch.multiple(atomic, **ROUTES[route]):
        with pytest.raises(RuntimeError):
            with atomic.AtomicFile(target) as f:
                f.write(b"partial")
                raise RuntimeError("interrupted")
        f2 = atomic.AtomicFile(target)
        f2.write(b"dropped")
        f2.abort()
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.txt"]


def test_new_file_gets_the_umask_mode(tmp_path):
    old = os.umask(0o027)
    try:
        atomic.write_text_atomic(tmp_path / "n.txt", "x")
    finally:
        os.umask(old)
    assert (tmp_path / "n.txt").stat().st_mode & 0o777 == 0o640


def test_missing_folder_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        atomic.write_text_atomic(tmp_path / "nope" / "f.txt", "x")
