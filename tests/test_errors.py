"""smile_marl.errors: one line, exit status 2, for a user's mistake or the storage's."""

from __future__ import annotations

import errno

import pytest

from smile_marl.errors import exit_on_user_error, one_line


def test_a_full_disk_is_one_line_and_other_os_errors_pass(capsys, monkeypatch) -> None:
    monkeypatch.delenv("SMILE_DEBUG", raising=False)
    with pytest.raises(SystemExit) as exit_, exit_on_user_error("smile-train"):
        raise OSError(errno.ENOSPC, "No space left on device", "/runs/x/metrics.csv")
    assert exit_.value.code == 2
    [line] = capsys.readouterr().err.strip().splitlines()
    assert line.startswith("smile-train: cannot write (/runs/x/metrics.csv): No space left")
    with pytest.raises(PermissionError), exit_on_user_error("smile-train"):
        raise PermissionError(errno.EACCES, "Permission denied")  # not the storage's: raised
    monkeypatch.setenv("SMILE_DEBUG", "1")
    with pytest.raises(OSError), exit_on_user_error("smile-train"):
        raise OSError(errno.ENOSPC, "No space left on device")


def test_one_line_escapes_control_characters() -> None:
    text = one_line(ValueError("key 'a\x1b[2Jb'\nsecond line\r"))
    assert text == "key 'a\\x1b[2Jb' second line"


def test_a_planted_file_is_one_line(capsys, monkeypatch) -> None:
    from smile_marl.runs.safe_files import UnsafeFile

    monkeypatch.delenv("SMILE_DEBUG", raising=False)
    with pytest.raises(SystemExit) as exit_, exit_on_user_error("smile-train"):
        raise UnsafeFile("/runs/x/provenance.jsonl", "a symbolic link (not followed)")
    assert exit_.value.code == 2
    [line] = capsys.readouterr().err.strip().splitlines()
    assert line == (
        "smile-train: refused '/runs/x/provenance.jsonl': a symbolic link (not followed) "
        "(nothing was read from or written to it)"
    )
