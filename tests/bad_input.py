"""The error contract, checked in one place for the bad-input batteries (tests/test_bad_input_*.py).

A refused command must: exit with the expected status (2 for bad input, 1 for a failure during the
computation), print exactly one ``error:`` line on stderr and nothing that looks like a traceback,
name the option, field or file it refuses, and leave the working folder as it was (no new file, no
temporary file, no existing file changed).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

from epicycle.cli.app import main


def snapshot(folder: Path) -> dict[str, tuple[str, int]]:
    """Every file under ``folder`` with its content hash and permission bits."""
    state = {}
    for path in sorted(folder.rglob("*")):
        if path.is_file():
            digest = hashlib.sha256(path.read_bytes()).hexdigest()
            state[str(path.relative_to(folder))] = (digest, path.stat().st_mode & 0o777)
        elif path.is_dir():
            state[str(path.relative_to(folder)) + "/"] = ("dir", 0)
    return state


def place(path: Path, content: str | bytes | None) -> None:
    """Put a bad input file at ``path``: a folder (``None``), raw bytes, or UTF-8 text."""
    if content is None:
        path.mkdir()
    elif isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, "utf-8")


def refused(capsys, folder: Path, args: list[str], needle: str | None = None, code: int = 2) -> str:
    """Run ``epicycle ARGS`` in-process from ``folder`` and assert the error contract.

    Returns the error line. ``needle`` (case-insensitive) must appear in it: the option, field or
    file the error names.
    """
    before = snapshot(folder)
    cwd = os.getcwd()
    os.chdir(folder)
    try:
        status = main([str(a) for a in args])
    except BaseException as e:  # anything escaping main() would be a traceback for the user
        raise AssertionError(f"epicycle {' '.join(map(str, args))} raised {type(e).__name__}: {e}") from e
    finally:
        os.chdir(cwd)
    captured = capsys.readouterr()
    lines = [line for line in captured.err.splitlines() if line.strip()]
    errors = [line for line in lines if line.startswith("error:")]
    context = f"epicycle {' '.join(map(str, args))}: exit {status}, stderr {captured.err!r}"
    assert status == code, context
    assert len(errors) == 1, context
    assert "Traceback" not in captured.err and "Traceback" not in captured.out, context
    if needle is not None:
        assert needle.lower() in errors[0].lower(), context
    after = snapshot(folder)
    assert after == before, f"{context}: files changed: {set(after.items()) ^ set(before.items())}"
    return errors[0]
